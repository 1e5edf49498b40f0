"""A measured run as every comparison with the model sees it: samples, conditions, and
how to drive the model by it.

A comparison reads only what a rig records (time stamps, channels, the run's
conditions); runs reach it as ``MeasuredRun`` values, built from run files by
campaign/analysis/measured_reader.py for both reports. Recorded samples may have gaps (lost
frames) and NaN (values a sensor could not give); they are kept as recorded and never
filled in, except that the displacement driving the model is interpolated across them
(the actuator moved on while the frames were lost). An analysis that needs uniform
samples throughout (the validation report's cycle means and loops) takes the run's
longest clean stretch instead (``MeasuredRun.clean_stretch``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from model.excitation import MeasuredDisplacement
from model.experiment import Experiment


@dataclass(frozen=True)
class MeasuredRun:
    """One recorded run: time (s, with gaps as recorded), channels (SI), conditions."""

    run_id: str
    kind: str
    time_s: np.ndarray = field(repr=False)
    channels: dict[str, np.ndarray] = field(repr=False)
    sample_rate_hz: float
    load_ohm: float | None
    accumulator_l: float
    frequency_hz: float | None = None
    amplitude_m: float | None = None
    quantisation: dict[str, float] = field(default_factory=dict, repr=False)
    """One ADC count per channel, in the channel's unit (absent: not known)."""

    def __post_init__(self) -> None:
        if "displacement_m" not in self.channels:
            raise ValueError(f"run {self.run_id} has no displacement_m channel: the model is driven by it")
        if self.time_s.size < 64:
            raise ValueError(f"run {self.run_id} has {self.time_s.size} samples; a comparison needs at least 64")

    @property
    def period_s(self) -> float | None:
        return 1.0 / self.frequency_hz if self.frequency_hz else None

    def conditions(self) -> dict[str, float | None]:
        """The run's conditions under unit-named keys (None: not set)."""
        return {"load_ohm": self.load_ohm, "accumulator_l": self.accumulator_l,
                "frequency_hz": self.frequency_hz, "amplitude_m": self.amplitude_m}

    def sequence(self) -> np.ndarray:
        """Sample index of each recorded sample on the run's uniform grid."""
        return np.rint((self.time_s - self.time_s[0]) * self.sample_rate_hz).astype(np.int64)

    def uniform_displacement(self) -> tuple[np.ndarray, np.ndarray]:
        """Time from 0 on the uniform grid and the displacement, interpolated across gaps."""
        seq = self.sequence()
        x = np.asarray(self.channels["displacement_m"], dtype=float)
        ok = np.isfinite(x)
        t = np.arange(seq[-1] + 1) / self.sample_rate_hz
        return t, np.interp(t, seq[ok] / self.sample_rate_hz, x[ok])

    def experiment(self) -> Experiment:
        """The experiment that predicts this run: the model driven by its displacement."""
        t, x = self.uniform_displacement()
        drive = MeasuredDisplacement(t, x, period_s=self.period_s)
        kind = "open_circuit" if self.load_ohm is None else "displacement"
        return Experiment(kind, drive, self.load_ohm, self.accumulator_l, float(t[-1]))

    def clean_stretch(self, channels: Sequence[str]) -> MeasuredRun:
        """The run cut to its longest stretch without gaps and with every one of channels finite."""
        lo, hi = longest_clean_stretch(self.sequence(), {c: self.channels[c] for c in channels})
        return replace(self, time_s=self.time_s[lo:hi], channels={c: v[lo:hi] for c, v in self.channels.items()})

    def initial_value(self, channel: str, window_s: float = 0.002) -> float:
        """The channel's median over its first window_s: the state the run starts from."""
        n = max(1, int(math.ceil(window_s * self.sample_rate_hz)))
        first = np.asarray(self.channels[channel][:n], dtype=float)
        return float(np.nanmedian(first)) if np.any(np.isfinite(first)) else math.nan


def longest_clean_stretch(seq: np.ndarray, data: dict[str, np.ndarray]) -> tuple[int, int]:
    """[lo, hi) of the longest run of consecutive sequence numbers with every value finite."""
    good = np.logical_and.reduce([np.isfinite(v) for v in data.values()]) if data else np.ones(seq.size, bool)
    breaks = np.flatnonzero(np.diff(seq.astype(np.int64)) != 1) + 1
    best = (0, 0)
    for a, b in zip(np.r_[0, breaks], np.r_[breaks, seq.size]):
        padded = np.r_[False, good[a:b], False]
        edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
        for start, stop in zip(edges[::2], edges[1::2]):
            if stop - start > best[1] - best[0]:
                best = (a + int(start), a + int(stop))
    return best
