"""Prediction against measurement, sample by sample, on a decimated grid.

Each run is prepared once: the model's input (the measured displacement, its velocity and
acceleration, model/differentiate.py) on a uniform grid at ``rate_hz``, and the recorded
samples that fall on that grid. The diagnosis compares at 1 kHz by default: the rig's
signals have no content the model resolves above a few hundred hertz, the measurement
noise stays white (every tenth 10 kHz sample, not averages), and the model's cost is set
by its own adaptive steps, not by the output rate.

The first and last ``edge_s`` of a run are left out of the comparison: the zero-phase
filter that differentiates the displacement is least accurate at the ends.

A ``sensor_skew`` (model/mechanisms.py) is applied here, not in the model: channel c
measured with delay tau_c is compared with the prediction at t - tau_c.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from model.comparison import convention as comparison
from model.comparison.measured_run import MeasuredRun
from model.comparison.noise import noise_std

DEFAULT_RATE_HZ = 1000.0
DEFAULT_EDGE_S = 0.05


@dataclass(frozen=True)
class PreparedRun:
    """One run ready for comparison; small enough to ship to a worker process."""

    run_id: str
    kind: str
    load_ohm: float | None
    accumulator_l: float
    frequency_hz: float | None
    amplitude_m: float | None
    rate_hz: float
    drive: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False)
    """Displacement (m), velocity (m/s), acceleration (m/s2) at k / rate_hz, k = 0, 1, ..."""
    initial: dict[str, float] = field(repr=False)
    index: np.ndarray = field(repr=False)
    """Grid index of each compared sample."""
    measured: dict[str, np.ndarray] = field(repr=False)
    noise_std: dict[str, float] = field(repr=False)
    scale: dict[str, float] = field(repr=False)
    """Range (max - min) of each measured channel: the NRMSE's normaliser."""

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(self.measured)

    @property
    def period_s(self) -> float | None:
        return 1.0 / self.frequency_hz if self.frequency_hz else None

    @property
    def time_s(self) -> np.ndarray:
        """Time of each compared sample from the run's start (s)."""
        return self.index / self.rate_hz

    @property
    def n_grid(self) -> int:
        return self.drive[0].size

    def conditions(self) -> dict[str, float | None]:
        return {"load_ohm": self.load_ohm, "accumulator_l": self.accumulator_l,
                "frequency_hz": self.frequency_hz, "amplitude_m": self.amplitude_m}

    def weight(self, channel: str) -> float:
        """1 / (N range^2): the weight that turns a sum of squares into an NRMSE^2."""
        return 1.0 / (self.index.size * self.scale[channel] ** 2)


def prepare(run: MeasuredRun, rate_hz: float = DEFAULT_RATE_HZ, edge_s: float = DEFAULT_EDGE_S) -> PreparedRun:
    """Decimate a measured run onto the comparison grid and estimate its noise."""
    step = max(1, int(round(run.sample_rate_hz / rate_hz)))
    grid_rate = run.sample_rate_hz / step
    exp = run.experiment()
    n_grid = int(math.floor(exp.duration_s * grid_rate + 1e-9)) + 1
    drive = exp.excitation.sample(np.arange(n_grid) / grid_rate)
    seq = run.sequence()
    edge = int(math.ceil(edge_s * run.sample_rate_hz))
    names = run.compared()
    keep = (seq % step == 0) & (seq >= edge) & (seq <= seq[-1] - edge)
    for c in names:
        keep &= np.isfinite(run.channels[c])
    measured = {c: np.asarray(run.channels[c], dtype=float)[keep] for c in names}
    return PreparedRun(
        run_id=run.run_id, kind=run.kind, load_ohm=run.load_ohm, accumulator_l=run.accumulator_l,
        frequency_hz=run.frequency_hz, amplitude_m=run.amplitude_m, rate_hz=grid_rate, drive=drive,
        initial={c: v for c in run.channels if math.isfinite(v := run.initial_value(c))},
        index=seq[keep] // step, measured=measured,
        noise_std={c: noise_std(_finite(run.channels[c]), run.quantisation.get(c, math.nan)) for c in names},
        scale={c: _range(measured[c]) for c in names},
    )


def _finite(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return values[np.isfinite(values)]


def _range(values: np.ndarray) -> float:
    span = comparison.measured_range(values)
    return span if span > 0 else 1.0


def at_samples(run: PreparedRun, grid: Mapping[str, np.ndarray], skews_s: Mapping[str, float]) -> dict[str, np.ndarray]:
    """The prediction at the compared samples, each channel delayed by its skew."""
    out = {}
    for c in run.channels:
        tau = skews_s.get(c, 0.0)
        if tau == 0.0:
            out[c] = grid[c][run.index]
        else:
            k = np.arange(run.n_grid)
            out[c] = np.interp(run.index - tau * run.rate_hz, k, grid[c])
    return out


def residuals(run: PreparedRun, predicted: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Measured minus predicted (model/comparison.py), per channel, at the compared samples."""
    return {c: comparison.residual(run.measured[c], predicted[c]) for c in run.channels}


def nrmse(run: PreparedRun, predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The NRMSE (model/comparison.py), per channel."""
    return {c: comparison.nrmse(run.measured[c], predicted[c], run.scale[c]) for c in run.channels}
