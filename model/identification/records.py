"""One run reduced for identification: its conditions and its measured channels,
zero-phase filtered and resampled at a modest analysis rate.

Every channel goes through the same filter, model/differentiate.py's zero-phase
Butterworth low-pass (30 Hz, far above the 0.5-2 Hz excitation and its harmonics), and
the speed and displacement are differentiated after it. Because the filter is linear and
time-invariant, every linear balance the fits use (Eq 29 for the circuit, Eq 26 for the
shaft) holds for the filtered signals term by term, while quantisation and noise are
gone. Filtered to 30 Hz, the signals lose nothing when kept at 200 Hz: a run shrinks 50
times, so an archive is identified in bounded memory.

Settling: a run starts from rest. Its settled part is the whole excitation cycles
(blocks of STEADY_BLOCK_S for offline runs, which have no cycle), aligned to the end of
the run, from the first one after which every cycle's mean shaft speed is within
SETTLE_TOLERANCE of the last cycle's. Means (efficiencies, flows, offline means) are
taken over it. The dynamic fits use every sample away from the filter's edge effects at
both ends and above MIN_SPEED_RAD_S (Coulomb friction and stiction at very low speed are
not in Eq 25): transients carry most of the information on the shaft inertia.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from model.differentiate import DEFAULT_CUTOFF_HZ, smooth_derivatives

ANALYSIS_RATE_HZ = 200.0
EDGE_S = 0.2
"""Filter edge effects: samples this close to either end are not used."""
MIN_SPEED_RAD_S = 5.0
SETTLE_TOLERANCE = 0.005
STEADY_BLOCK_S = 0.5
RAIL_REACH_PERIODS = 3.0
"""How far (in periods of the filter's cut-off) a reading on a rail moves the filtered signals."""
DERIVATIVES = {"displacement_m": "velocity_m_s", "speed_rad_s": "speed_rate_rad_s2"}
"""Channels differentiated after filtering, and the name of their derivative."""


@dataclass(frozen=True, eq=False)
class RunRecord:
    """A reduced run. channels: measured channels (SI, gauge pressures) filtered and at
    the analysis rate, plus velocity_m_s (from the displacement) and speed_rate_rad_s2."""

    run_id: str
    kind: str
    """sine, open_circuit or offline_generator."""
    time_s: np.ndarray = field(repr=False)
    channels: Mapping[str, np.ndarray] = field(repr=False)
    settled: slice
    """Samples of the settled whole cycles (or steady blocks, offline)."""
    dynamic: np.ndarray = field(repr=False)
    """Mask of the samples the dynamic fits may use."""
    load_ohm: float | None = None
    frequency_hz: float | None = None
    amplitude_m: float | None = None
    accumulator_l: float | None = None
    drive_speed_rad_s: float | None = None
    start: Mapping[str, float] = field(default_factory=dict)
    """Each channel's first sample as recorded (unfiltered): a run recorded from rest
    shows the circuit at the tank pressure there (return_pressure.py)."""
    unread: np.ndarray | None = field(default=None, repr=False)
    """Mask of the samples within the filter's reach of a reading on a transducer's rail:
    the value there is only known to lie at or beyond the rail (None: no rail reached)."""
    balance_mask: np.ndarray | None = field(default=None, repr=False)
    """Mask of the samples the shaft-balance fits may use (None: all): a model-form
    reading leaves the unread ones out (model_form.py)."""

    @property
    def settled_balance(self) -> slice | np.ndarray:
        """The settled samples the shaft-balance fits use."""
        if self.balance_mask is None:
            return self.settled
        return np.flatnonzero(self.balance_mask[self.settled]) + self.settled.start

    @property
    def sample_rate_hz(self) -> float:
        return (self.time_s.size - 1) / (self.time_s[-1] - self.time_s[0])

    @property
    def window_s(self) -> tuple[float, float]:
        """Start and end time of the settled part."""
        return float(self.time_s[self.settled][0]), float(self.time_s[self.settled][-1])

    def has(self, *names: str) -> bool:
        return all(name in self.channels for name in names)

    @property
    def period_s(self) -> float:
        return cycle_period_s(self.kind, self.frequency_hz)

    def cycles(self) -> list[slice]:
        """The settled part cut into its whole cycles (blocks, offline)."""
        per = self.period_s * self.sample_rate_hz
        first, last = self.settled.start, self.settled.stop - 1
        edges = [first + int(round(k * per)) for k in range(int(round((last - first) / per)))] + [last]
        return [slice(a, b + 1) for a, b in zip(edges[:-1], edges[1:])]

    def mean(self, values: np.ndarray, samples: slice | None = None) -> float:
        """Time average (trapezoidal) over the settled part, or over the samples given."""
        samples = self.settled if samples is None else samples
        t = self.time_s[samples]
        return float(np.trapezoid(values[samples], t) / (t[-1] - t[0]))


def known(value: float | None, name: str, record: RunRecord) -> float:
    """A condition the run's selection guarantees (a loaded run's load_ohm, a sine run's
    frequency_hz); ValueError if the run lacks it."""
    if value is None:
        raise ValueError(f"run {record.run_id} has no {name}")
    return value


def reduce_run(
    run_id: str, kind: str, sample_rate_hz: float, channels: Mapping[str, np.ndarray], *,
    t0_s: float = 0.0, load_ohm: float | None = None, frequency_hz: float | None = None,
    amplitude_m: float | None = None, accumulator_l: float | None = None,
    drive_speed_rad_s: float | None = None, cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    rate_hz: float = ANALYSIS_RATE_HZ, on_rail: np.ndarray | None = None,
) -> RunRecord:
    """Filter, differentiate and resample one uniformly sampled, gap-free run; on_rail:
    the samples (at sample_rate_hz) where a transducer read its rail."""
    if "speed_rad_s" not in channels:
        raise ValueError(f"run {run_id} has no speed_rad_s channel: every identification needs the shaft speed")
    step = max(1, int(round(sample_rate_hz / rate_hz)))
    reduced: dict[str, np.ndarray] = {}
    for name, values in channels.items():
        xs, rate, _ = smooth_derivatives(values, sample_rate_hz, cutoff_hz)
        reduced[name] = np.ascontiguousarray(xs[::step])
        if name in DERIVATIVES:
            reduced[DERIVATIVES[name]] = np.ascontiguousarray(rate[::step])
    n = reduced["speed_rad_s"].size
    time_s = t0_s + np.arange(n) * step / sample_rate_hz
    settled = settled_window(time_s, reduced["speed_rad_s"], cycle_period_s(kind, frequency_hz))
    inside = (time_s >= time_s[0] + EDGE_S) & (time_s <= time_s[-1] - EDGE_S)
    return RunRecord(
        run_id=run_id, kind=kind, time_s=time_s, channels=reduced, settled=settled,
        dynamic=inside & (np.abs(reduced["speed_rad_s"]) > MIN_SPEED_RAD_S),
        load_ohm=load_ohm, frequency_hz=frequency_hz, amplitude_m=amplitude_m,
        accumulator_l=accumulator_l, drive_speed_rad_s=drive_speed_rad_s,
        start={name: float(values[0]) for name, values in channels.items() if len(values)},
        unread=None if on_rail is None or not on_rail.any() else _within_reach(on_rail, sample_rate_hz, cutoff_hz)[::step],
    )


def _within_reach(mask: np.ndarray, sample_rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """The samples within RAIL_REACH_PERIODS cut-off periods of a marked one (the filter
    spreads a wrong reading that far)."""
    reach = int(math.ceil(RAIL_REACH_PERIODS / cutoff_hz * sample_rate_hz))
    counts = np.convolve(mask.astype(float), np.ones(2 * reach + 1), mode="same")
    return counts > 0.5


def cycle_period_s(kind: str, frequency_hz: float | None) -> float:
    """The excitation's period; STEADY_BLOCK_S for a run without one (offline)."""
    return STEADY_BLOCK_S if frequency_hz is None or kind == "offline_generator" else 1.0 / frequency_hz


def settled_window(time_s: np.ndarray, speed_rad_s: np.ndarray, period_s: float) -> slice:
    """The settled whole cycles (or blocks) of period_s, ending EDGE_S before the end of
    the run; at least the last one."""
    rate = (time_s.size - 1) / (time_s[-1] - time_s[0])
    per = period_s * rate
    first = int(math.ceil(EDGE_S * rate))
    last = time_s.size - 1 - first
    whole = int(math.floor((last - first) / per + 1e-9))
    if whole < 1:
        raise ValueError(
            f"the run is shorter than one whole cycle ({per / rate:g} s) plus {2 * EDGE_S:g} s: record longer runs"
        )
    edges = [last - int(round(k * per)) for k in range(whole, -1, -1)]
    means = np.array([speed_rad_s[a:b + 1].mean() for a, b in zip(edges[:-1], edges[1:])])
    off = np.abs(means - means[-1]) > SETTLE_TOLERANCE * max(abs(means[-1]), MIN_SPEED_RAD_S)
    start = int(np.flatnonzero(off)[-1]) + 1 if off.any() else 0
    return slice(edges[start], last + 1)
