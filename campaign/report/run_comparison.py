"""The validation report's comparison of one recorded run with the model: model/comparison
with the model settled from rest, over the run's settled whole cycles.

Reading: campaign/analysis/measured_reader.py (the diagnosis's reader), then the run's
longest clean stretch (MeasuredRun.clean_stretch: no gaps, no NaN in any channel the
report shows), since the report's cycle means, loops and eta_v need uniform samples.

Sampling: model.comparison.grid at COMPARISON_RATE_HZ by block means (Decimation.BLOCK_MEAN:
a 10 kHz run to 1 kHz; the block mean is the anti-alias filter, and it leaves 0.5-2 Hz
signals and their harmonics unchanged). The measured displacement drives the model on the
same grid, so predicted sample k is measured sample k: no interpolation.

Prediction: model.comparison.prediction with Start.SETTLED (from rest, led in by
LEAD_IN_CYCLES copies of the run's last whole cycle when the record starts in motion,
model.comparison.start; the phase of a two-cycle response resolved on the measured
speed). Window:
model.comparison.window's settled whole cycles, found on the measured speed as the
identification finds them.

A run the report cannot compare is an Unusable with the reason (campaign/analysis/usable.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from campaign.analysis.measured_reader import measured_run
from campaign.analysis.usable import Unusable
from campaign.planning.runs import known
from daq.channels import CHANNEL_NAMES
from daq.runfile import RunFile
from model.comparison.decimation import Decimation
from model.comparison.grid import prepare
from model.comparison.prediction import predict
from model.comparison.start import Start
from model.comparison.window import comparison_window
from model.parameters import ParameterSet
from model.vocabulary import SINE_KINDS

COMPARISON_RATE_HZ = 1000.0
INPUTS = ("displacement_m", "velocity_m_s")
"""The excitation: the model is driven by it, so it is not a prediction."""
POWER = "power_reg_w"
"""Regenerated power U^2 / R_L (Eq 30), derived from the voltage for loaded runs."""


@dataclass(frozen=True)
class Comparison:
    """Measured and predicted series of one run on one grid (time_s, the run's clock).

    channels: compared channel names; measured/predicted hold them and the inputs
    (velocity_m_s is the filtered displacement's, which drives the model, so measured and
    predicted are the same). window: the settled whole cycles. period_s: the excitation's.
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


def compare_run(run: RunFile, params: ParameterSet) -> Comparison | Unusable:
    """Read one run, predict it with params, and align the two (see the module); or why it cannot be."""
    reason = _unusable(run)
    if reason:
        return Unusable(run.run_id, str(run.path), reason)
    names = [n for n in CHANNEL_NAMES if n in run.channel_info and n != "velocity_m_s"]
    try:
        prepared = prepare(measured_run(run).clean_stretch(names), COMPARISON_RATE_HZ, edge_s=0.0,
                           decimation=Decimation.BLOCK_MEAN, channels=names, start=Start.SETTLED)
        window = comparison_window(prepared)
    except ValueError as exc:  # too short: for the filter, or for a whole cycle and the window's edges
        return Unusable(run.run_id, str(run.path), str(exc))
    grid = predict(params, prepared)
    measured = {**prepared.measured, "velocity_m_s": prepared.drive[1][prepared.index]}
    predicted = {n: values[prepared.index] for n, values in grid.items() if n in (*names, *INPUTS)}
    channels = [n for n in names if n not in INPUTS and n in predicted]
    load = run.condition("load_ohm")
    if load:
        for series in (measured, predicted):
            series[POWER] = series["voltage_v"] ** 2 / load
        channels.append(POWER)
    period_s = 1.0 / known(run.condition("frequency_hz"), "frequency_hz")
    return Comparison(run.run_id, run.kind, dict(run.conditions), period_s, prepared.start_s + prepared.time_s,
                      measured, predicted, tuple(channels), window)


def _unusable(run: RunFile) -> str | None:
    """Why the run cannot be predicted here, if it cannot."""
    if run.kind not in SINE_KINDS:
        return f"kind {run.kind} is not predicted here (only {', '.join(SINE_KINDS)} runs)"
    if run.state != "complete":
        return f"run is {run.state}, not complete"
    missing = [n for n in ("displacement_m", "speed_rad_s") if n not in run.channel_info]
    if missing:
        return (f"no {' or '.join(missing)} channel: the prediction is driven by the displacement "
                "and settles on the speed")
    if not run.condition("frequency_hz") or not run.condition("accumulator_l"):
        return "no frequency_hz or accumulator_l in its conditions"
    if run.kind == "sine" and not run.condition("load_ohm"):
        return "a sine run without load_ohm in its conditions"
    return None
