"""Where the model's prediction of a measured run starts (prediction.py), a choice each
comparison makes once, when it prepares the run (grid.py):

- ``Start.MEASURED`` (the diagnosis): from the state the run starts in, the measured
  pressures, speed and current; the model should follow the run from its first sample.
- ``Start.SETTLED`` (the validation report, which judges the model's settled response):
  from rest. A run that starts at rest (speed below
  model.identification.records.MIN_SPEED_RAD_S) is predicted as it is. A run that starts
  in motion (the rig settled before recording) is preceded by LEAD_IN_CYCLES copies of its
  last whole cycle counted from its start, so the phase runs on without a jump: the 0.75 L
  accumulator at 1 Hz/25 mm settles to 0.1 % of its mean speed within 15 cycles. Some
  settled responses repeat every two cycles, not every one (open circuit at 1 Hz/20 mm:
  cycle mean speeds alternate 96 and 103 rad/s); which of the two phases a run is in
  depends on its history before the record, which the record does not hold, so both are
  tried (LEAD_IN_CYCLES and one cycle more). The lead-in is filtered with the record, at
  the run's own rate, so the drive runs into the record without the filter's edge at its
  first sample.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from model.comparison.measured_run import MeasuredRun
from model.excitation import MeasuredDisplacement
from model.identification.records import MIN_SPEED_RAD_S

LEAD_IN_CYCLES = 20
PHASES = (LEAD_IN_CYCLES, LEAD_IN_CYCLES + 1)
"""The lead-ins tried for a run that starts in motion: both phases of a two-cycle response."""


class Start(Enum):
    """Where the prediction starts (see the module)."""

    MEASURED = "from the measured state"
    SETTLED = "settled from rest"


def lead_in_cycles(initial_speed_rad_s: float) -> tuple[int, ...]:
    """Lead-ins settled from rest tries: none for a run that starts at rest, otherwise both
    phases of a two-cycle response."""
    return (0,) if abs(initial_speed_rad_s) < MIN_SPEED_RAD_S else PHASES


def lead_in(series: np.ndarray, cycle_samples: int, cycles: int) -> np.ndarray:
    """cycles copies of the last whole cycle counted from the first sample."""
    whole = (series.size - 1) // cycle_samples
    if whole < 1:
        raise ValueError(f"shorter than one excitation cycle ({cycle_samples} samples)")
    first = (whole - 1) * cycle_samples
    return np.tile(series[first:first + cycle_samples], cycles)


def led_in(run: MeasuredRun, cycles: int) -> tuple[MeasuredDisplacement, float]:
    """The run's displacement after cycles copies of its last whole cycle, filtered as one,
    and the lead-in's duration (s): the record's first sample is at that time."""
    if run.period_s is None:
        raise ValueError(f"run {run.run_id} has no excitation period to repeat")
    _, x = run.uniform_displacement()
    lead = lead_in(x, round(run.period_s * run.sample_rate_hz), cycles)
    joined = np.concatenate([lead, x])
    return MeasuredDisplacement(np.arange(joined.size) / run.sample_rate_hz, joined), lead.size / run.sample_rate_hz
