"""Prediction against measurement, sample by sample, on a decimated grid.

Each run is prepared once: the model's input (the measured displacement, its velocity and
acceleration, model/differentiate.py) on a uniform grid at ``rate_hz``, and the recorded
samples that fall on that grid. Both reports compare at 1 kHz by default: the rig's
signals have no content the model resolves above a few hundred hertz, and the model's
cost is set by its own adaptive steps, not by the output rate. How the samples come down
to the grid is decimation.py's choice: every tenth 10 kHz sample for the diagnosis (the
measurement noise stays white), block means for the validation report. Where the
prediction will start is chosen here too (start.py): a run to be settled from rest that
starts in motion gets its lead-in drive.

The first and last ``edge_s`` of a run are left out of the comparison: the zero-phase
filter that differentiates the displacement is least accurate at the ends (the settled
window, window.py, leaves out more: the validation report prepares with edge_s = 0).

A ``sensor_skew`` (model/mechanisms.py) is applied here, not in the model: channel c
measured with delay tau_c is compared with the prediction at t - tau_c.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from model.comparison import convention as comparison
from model.comparison.decimation import Decimation, decimated
from model.comparison.measured_run import MeasuredRun
from model.comparison.noise import noise_std
from model.comparison.start import Start, lead_in_cycles, led_in
from model.vocabulary import COMPARED_CHANNELS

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
    """Per recorded sample (on a PICK grid, per compared sample)."""
    scale: dict[str, float] = field(repr=False)
    """Range (max - min) of each measured channel: the NRMSE's normaliser."""
    start_s: float = 0.0
    """Grid sample 0 on the run's clock (s): its first recorded sample, or the first block's centre."""
    start: Start = Start.MEASURED
    lead_in: tuple[np.ndarray, ...] = field(default=(), repr=False)
    """Start.SETTLED, a run that starts in motion: the drive over the most lead-in cycles
    start.lead_in_cycles tries, on the grid before sample 0 (empty: no lead-in)."""

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(self.measured)

    @property
    def period_s(self) -> float | None:
        return 1.0 / self.frequency_hz if self.frequency_hz else None

    @property
    def time_s(self) -> np.ndarray:
        """Time of each compared sample from grid sample 0 (s); start_s + time_s is the run's clock."""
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


def compared_channels(run: MeasuredRun) -> tuple[str, ...]:
    """The compared channels (model/vocabulary.py) the run recorded; current only with a load."""
    return tuple(c for c in COMPARED_CHANNELS if c in run.channels and (c != "current_a" or run.load_ohm is not None))


def prepare(run: MeasuredRun, rate_hz: float = DEFAULT_RATE_HZ, edge_s: float = DEFAULT_EDGE_S,
            decimation: Decimation = Decimation.PICK, channels: Sequence[str] | None = None,
            start: Start = Start.MEASURED) -> PreparedRun:
    """Decimate a measured run onto the comparison grid and estimate its noise, to be
    predicted from start; channels: those compared (default compared_channels(run)), kept where
    every one of them is finite."""
    step = max(1, int(round(run.sample_rate_hz / rate_hz)))
    grid_rate = run.sample_rate_hz / step
    names = compared_channels(run) if channels is None else tuple(channels)
    n_grid, index, values, keep = decimated(run, names, step, decimation)
    centre_s = 0.5 * decimation.span(step) / run.sample_rate_hz
    lead, drive = _drive(run, start, centre_s, grid_rate, n_grid)
    seq = run.sequence()
    edge = int(math.ceil(edge_s * run.sample_rate_hz))
    keep &= (index * step >= edge) & (index * step + decimation.span(step) <= seq[-1] - edge)
    for c in names:
        keep &= np.isfinite(values[c])
    measured = {c: values[c][keep] for c in names}
    return PreparedRun(
        run_id=run.run_id, kind=run.kind, load_ohm=run.load_ohm, accumulator_l=run.accumulator_l,
        frequency_hz=run.frequency_hz, amplitude_m=run.amplitude_m, rate_hz=grid_rate, drive=drive,
        initial={c: v for c in run.channels if math.isfinite(v := run.initial_value(c))},
        index=index[keep], measured=measured,
        noise_std={c: noise_std(_finite(run.channels[c]), run.quantisation.get(c, math.nan)) for c in names},
        scale={c: _range(measured[c]) for c in names},
        start_s=float(run.time_s[0]) + centre_s, start=start, lead_in=lead,
    )


def _drive(run: MeasuredRun, start: Start, centre_s: float, grid_rate: float, n_grid: int,
           ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The lead-in's drive (empty without one) and the drive at centre_s + k / grid_rate."""
    speed = run.initial_value("speed_rad_s") if "speed_rad_s" in run.channels else 0.0
    cycles = max(lead_in_cycles(speed)) if start is Start.SETTLED else 0
    if cycles == 0:
        return (), run.experiment().excitation.sample(centre_s + np.arange(n_grid) / grid_rate)
    excitation, lead_s = led_in(run, cycles)
    before = int(lead_s * grid_rate + 1e-9)
    x, v, a = excitation.sample(lead_s + centre_s + np.arange(-before, n_grid) / grid_rate)
    return (x[:before], v[:before], a[:before]), (x[before:], v[before:], a[before:])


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
    """Measured minus predicted (convention.py), per channel, at the compared samples."""
    return {c: comparison.residual(run.measured[c], predicted[c]) for c in run.channels}


def nrmse(run: PreparedRun, predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The NRMSE (convention.py), per channel."""
    return {c: comparison.nrmse(run.measured[c], predicted[c], run.scale[c]) for c in run.channels}
