"""The refilling chamber's pressure: where a wrong tank pressure shows (return_pressure).

While one chamber delivers oil to the line, the other refills from the tank through its
inlet check valve (Eqs 8-9), so its pressure sits at the tank pressure P_r less the
valve's cracking pressure and flow drop, down to cavitation when the tank is open and the
refill flow high. The refilling chamber is the one at the lower pressure; its measured
pressure against the predicted one is the tank pressure's signature, on the measured
chamber pressures alone (p_cap_pa and p_rod_pa).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.comparison.grid import PreparedRun

CHAMBERS = ("p_cap_pa", "p_rod_pa")


@dataclass(frozen=True)
class RefillError:
    rms_pa: float
    """RMS of measured minus predicted refilling-chamber pressure."""
    bias_pa: float
    """Mean of measured minus predicted."""


def refill_error(runs: Sequence[PreparedRun], predictions: Mapping[str, Mapping[str, np.ndarray]]) -> RefillError | None:
    """Over these runs, the refilling chamber's measured pressure against the predicted
    one (None when no run recorded both chamber pressures)."""
    errors = []
    for run in runs:
        if not all(c in run.channels for c in CHAMBERS):
            continue
        measured = np.minimum(run.measured["p_cap_pa"], run.measured["p_rod_pa"])
        predicted = np.minimum(predictions[run.run_id]["p_cap_pa"], predictions[run.run_id]["p_rod_pa"])
        errors.append(measured - predicted)
    if not errors:
        return None
    e = np.concatenate(errors)
    return RefillError(float(math.sqrt(np.mean(e * e))), float(np.mean(e)))
