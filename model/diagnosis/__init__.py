"""Diagnosis: where and why the model departs from measured runs (issue 6).

A run, its comparison grid, its noise and the model's prediction of it are in
model/comparison/ (shared with the validation report). One idea per module: split
(hold-out by condition), metrics (residual metrics), fitting (candidate fits), significance (held-out test), balances and sparse (balance residuals and
their terms), evidence (what the balances say about a candidate), selection (ranking and
forward selection), gain (power and efficiency), findings (the JSON), diagnose (all of it).
"""

from model.comparison.measured_run import MeasuredRun
from model.diagnosis.diagnose import Diagnosis, Settings, diagnose
from model.diagnosis.split import Split, SplitError

__all__ = ["Diagnosis", "MeasuredRun", "Settings", "Split", "SplitError", "diagnose"]
