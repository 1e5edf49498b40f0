"""The model's prediction of one recorded run, driven by the run's measured displacement.

Sampling: the run's longest clean stretch (campaign.analysis.identification.longest_clean_stretch:
no gaps, no NaN) is averaged in blocks down to at most COMPARISON_RATE_HZ (a 10 kHz run
to 1 kHz: the block mean is the anti-alias filter, and it leaves 0.5-2 Hz signals and
their harmonics unchanged). The block-averaged displacement drives the model
(model.MeasuredDisplacement, which low-pass filters and differentiates it), the model is
output on the same grid, so predicted sample k is measured sample k: no interpolation.

Lead-in: the model starts from rest. A record that starts with the shaft at rest (below
model.identification.records.MIN_SPEED_RAD_S) is simulated as it is. A record that starts
in motion (the rig settled before recording) is preceded by LEAD_IN_CYCLES copies of its
last whole cycle counted from its start, so the phase runs on without a jump: the 0.75 L
accumulator at 1 Hz/25 mm settles to 0.1 % of its mean speed within 15 cycles. Some settled responses repeat every two cycles, not every one (open circuit at 1 Hz/20 mm:
cycle mean speeds alternate 96 and 103 rad/s); which of the two phases a run is in depends
on its history before the record, which the record does not hold. Both phases are
simulated (LEAD_IN_CYCLES and one cycle more) and the one nearer the measured speed over
the window is kept; for a response that repeats every cycle the two are the same.

Comparison window: the run's settled whole cycles, found on the measured speed by
model.identification.records.settled_window, as the identification does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from campaign.analysis.identification import longest_clean_stretch
from daq.channels import CHANNEL_NAMES
from daq.runfile import RunFile
from model import Experiment, MeasuredDisplacement, ParameterSet, simulate
from model.differentiate import smooth_derivatives
from model.identification.records import MIN_SPEED_RAD_S, settled_window

COMPARISON_RATE_HZ = 1000.0
LEAD_IN_CYCLES = 20
KINDS = ("sine", "open_circuit")
INPUTS = ("displacement_m", "velocity_m_s")
"""The excitation: the model is driven by it, so it is not a prediction."""
POWER = "power_reg_w"
"""Regenerated power U^2 / R_L (Eq 30), derived from the voltage for loaded runs."""


class NotComparable(ValueError):
    """The run cannot be predicted; the message says why."""


@dataclass(frozen=True)
class Comparison:
    """Measured and predicted series of one run on one grid (time_s, the run's clock).

    channels: compared channel names; measured/predicted hold them and the inputs
    (measured velocity_m_s from the filtered displacement, predicted the model's, which
    comes from the same displacement through the same filter).
    window: the settled whole cycles. period_s: the excitation's.
    """

    run_id: str
    kind: str
    conditions: dict
    period_s: float
    time_s: np.ndarray = field(repr=False)
    measured: dict[str, np.ndarray] = field(repr=False)
    predicted: dict[str, np.ndarray] = field(repr=False)
    channels: tuple[str, ...]
    window: slice

    @property
    def load_ohm(self) -> float | None:
        return self.conditions.get("load_ohm")

    @property
    def accumulator_l(self) -> float:
        return self.conditions["accumulator_l"]

    @property
    def sample_rate_hz(self) -> float:
        return (self.time_s.size - 1) / (self.time_s[-1] - self.time_s[0])

    @property
    def window_s(self) -> tuple[float, float]:
        return float(self.time_s[self.window][0]), float(self.time_s[self.window][-1])


def compare_run(run: RunFile, params: ParameterSet) -> Comparison:
    """Read one run, predict it with params, and align the two (see the module)."""
    period_s, accumulator_l = _check(run)
    names = [n for n in CHANNEL_NAMES if n in run.channel_info and n != "velocity_m_s"]
    time_s, measured = _measured(run, names)
    rate = (time_s.size - 1) / (time_s[-1] - time_s[0])
    try:
        window = settled_window(time_s, measured["speed_rad_s"], period_s)
    except ValueError as exc:  # shorter than a whole cycle and the filter's edges
        raise NotComparable(str(exc)) from exc
    predicted = _best_prediction(run, params, measured, rate, round(period_s * rate), accumulator_l, window)
    measured["velocity_m_s"] = smooth_derivatives(measured["displacement_m"], rate)[1]
    channels = [n for n in names if n not in INPUTS and n in predicted]
    load = run.condition("load_ohm")
    if load:
        for series in (measured, predicted):
            series[POWER] = series["voltage_v"] ** 2 / load
        channels.append(POWER)
    return Comparison(run.run_id, run.kind, dict(run.conditions), period_s, time_s, measured,
                      {n: predicted[n].copy() for n in (*channels, *INPUTS)}, tuple(channels), window)


def lead_in(displacement_m: np.ndarray, cycle_samples: int, cycles: int) -> np.ndarray:
    """cycles copies of the last whole cycle counted from the first sample."""
    whole = (displacement_m.size - 1) // cycle_samples
    if whole < 1:
        raise NotComparable(f"shorter than one excitation cycle ({cycle_samples} samples)")
    start = (whole - 1) * cycle_samples
    return np.tile(displacement_m[start:start + cycle_samples], cycles)


def _check(run: RunFile) -> tuple[float, float]:
    """The excitation period and the accumulator, or why the run cannot be predicted."""
    if run.kind not in KINDS:
        raise NotComparable(f"kind {run.kind} is not predicted here (only {', '.join(KINDS)} runs)")
    if run.state != "complete":
        raise NotComparable(f"run is {run.state}, not complete")
    missing = [n for n in ("displacement_m", "speed_rad_s") if n not in run.channel_info]
    if missing:
        raise NotComparable(f"no {' or '.join(missing)} channel: the prediction is driven by the displacement "
                            "and settles on the speed")
    frequency_hz, accumulator_l = run.condition("frequency_hz"), run.condition("accumulator_l")
    if not frequency_hz or not accumulator_l:
        raise NotComparable("no frequency_hz or accumulator_l in its conditions")
    if run.kind == "sine" and not run.condition("load_ohm"):
        raise NotComparable("a sine run without load_ohm in its conditions")
    return 1.0 / frequency_hz, accumulator_l


def _measured(run: RunFile, names: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The longest clean stretch, block-averaged to at most COMPARISON_RATE_HZ."""
    seq = run.seq()
    data = {name: run.channel(name) for name in names}
    lo, hi = longest_clean_stretch(seq, data)
    step = max(1, math.ceil(run.sample_rate_hz / COMPARISON_RATE_HZ - 1e-9))
    n = (hi - lo) // step
    if n < 16:
        raise NotComparable("fewer than 16 consecutive, finite samples at the comparison rate")
    blocks = lambda v: v[lo:lo + n * step].reshape(n, step).mean(axis=1)  # noqa: E731
    time_s = run.t0_s + blocks(seq.astype(float)) / run.sample_rate_hz
    return time_s, {name: blocks(values.astype(float)) for name, values in data.items()}


def lead_in_cycles(speed_rad_s: np.ndarray) -> tuple[int, ...]:
    """No lead-in for a record that starts at rest; otherwise both phases of a two-cycle response."""
    return (0,) if abs(speed_rad_s[0]) < MIN_SPEED_RAD_S else (LEAD_IN_CYCLES, LEAD_IN_CYCLES + 1)


def _best_prediction(run: RunFile, params: ParameterSet, measured: dict[str, np.ndarray], rate_hz: float,
                     cycle_samples: int, accumulator_l: float, window: slice) -> dict[str, np.ndarray]:
    """Of the lead-ins lead_in_cycles allows, the prediction nearest the measured speed over the window."""
    x, speed = measured["displacement_m"], measured["speed_rad_s"]
    candidates = (_predict(run, params, x, lead_in(x, cycle_samples, cycles), rate_hz, accumulator_l)
                  for cycles in lead_in_cycles(speed))
    return min(candidates, key=lambda p: float(np.mean((p["speed_rad_s"][window] - speed[window]) ** 2)))


def _predict(run: RunFile, params: ParameterSet, displacement_m: np.ndarray, lead: np.ndarray, rate_hz: float,
             accumulator_l: float) -> dict[str, np.ndarray]:
    """The model's channels on the measured samples (the lead-in cut off)."""
    displacement_m = np.concatenate([lead, displacement_m])
    load = run.condition("load_ohm")
    kind = "displacement" if run.kind == "sine" else "open_circuit"
    excitation = MeasuredDisplacement(np.arange(displacement_m.size) / rate_hz, displacement_m)
    experiment = Experiment(kind, excitation, load if kind == "displacement" else None, accumulator_l,
                            (displacement_m.size - 1) / rate_hz)
    channels = simulate(params, experiment, sample_rate_hz=rate_hz).channels
    return {name: values[lead.size:] for name, values in channels.items()}  # views: Comparison copies what it keeps
