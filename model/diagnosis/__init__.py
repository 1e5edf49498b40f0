"""Diagnosis: where and why the model departs from measured runs (issue 6).

One idea per module: runs (what a run is), split (hold-out by condition), comparison and
prediction (the model driven by a run), noise, metrics (residual metrics), fitting
(candidate fits), significance (held-out test), balances and sparse (balance residuals and
their terms), evidence (what the balances say about a candidate), selection (ranking and
forward selection), gain (power and efficiency), findings (the JSON), diagnose (all of it).
"""

from model.comparison.measured_run import MeasuredRun
from model.diagnosis.diagnose import Diagnosis, Settings, diagnose
from model.diagnosis.split import Split, SplitError

__all__ = ["Diagnosis", "MeasuredRun", "Settings", "Split", "SplitError", "diagnose"]
