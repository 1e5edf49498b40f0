"""A measured run beside the model's prediction: one sign convention, one NRMSE.

Every comparison of a measurement with the model in regen (the validation report,
campaign/report/; the diagnosis, model/diagnosis/) uses these definitions:

    residual = measured - predicted           (what the model leaves unexplained:
                                               a positive bias means the model reads low)
    NRMSE    = sqrt(mean(residual^2)) / (max(measured) - min(measured))

over the samples compared. NRMSE is 0 for a perfect prediction and about 0.3 for one
that is right on average but misses the ripple.
"""

from __future__ import annotations

import numpy as np


def residual(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """measured - predicted, sample by sample, in the channel's unit."""
    return np.asarray(measured, dtype=float) - np.asarray(predicted, dtype=float)


def measured_range(measured: np.ndarray) -> float:
    """max - min of the measurement: the NRMSE's normaliser, in the channel's unit."""
    return float(np.max(measured) - np.min(measured))


def nrmse(measured: np.ndarray, predicted: np.ndarray, span: float | None = None) -> float:
    """RMS of the residual over the measured range (span, when the caller has it)."""
    e = residual(measured, predicted)
    return float(np.sqrt(np.mean(e * e)) / (measured_range(measured) if span is None else span))
