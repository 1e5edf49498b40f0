"""Which compared samples a comparison is judged over: decided by where the prediction
starts (start.py), so the rule is one.

- ``Start.MEASURED`` (the diagnosis): the model follows the run from its first sample, so
  every compared sample is judged (grid.py has already left out the filter's edges).
- ``Start.SETTLED`` (the validation report): the model starts from rest, led in to its
  settled response, so only the run's settled whole cycles are judged: found on the
  measured speed by model.identification.records.settled_window, as the identification
  finds them (whole cycles counted back from EDGE_S before the end, back to the last cycle
  whose mean speed is off the final one's by more than SETTLE_TOLERANCE). The cycles are
  counted in samples, so this needs compared samples without gaps: a run's clean stretch
  (MeasuredRun.clean_stretch) prepared with edge_s = 0.
"""

from __future__ import annotations

import numpy as np

from model.comparison.grid import PreparedRun
from model.comparison.start import Start
from model.identification.records import settled_window


def comparison_window(run: PreparedRun) -> slice:
    """The compared samples (positions in run.index) the comparison is judged over.

    Raises ValueError when a run to be settled is too short for a settled window (less
    than one whole cycle plus the edges), or its compared samples have gaps."""
    if run.start is Start.MEASURED:
        return slice(0, run.index.size)
    if run.period_s is None:
        raise ValueError("a run without an excitation period has no whole cycles to settle on")
    if np.any(np.diff(run.index) != 1):
        raise ValueError("the settled window counts cycles in samples: compare a run's clean stretch")
    return settled_window(run.time_s, run.measured["speed_rad_s"], run.period_s)
