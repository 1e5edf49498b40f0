"""The gain in what an engineer reads off a run: mean regenerated power and efficiency.

Over the whole excitation cycles of the second half of a run (the settled part; the
second half for a run without a period), from measured and from predicted channels alike:

    mean power P_reg = mean(U I)        (Eq 30; U^2 / R_L when no current was recorded)
    efficiency       = P_reg / mean(F v) (Eq 31, with the input power F v of Eq 7)

with v the velocity of the measured displacement that drives the model. The error of a
prediction is predicted minus measured (W for power; fraction, not per cent, for
efficiency); the held-out error is the mean absolute error over held-out runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.comparison.grid import PreparedRun


@dataclass(frozen=True)
class PowerEfficiency:
    mean_power_w: float
    efficiency: float


def settled(run: PreparedRun) -> np.ndarray:
    """Mask of compared samples over the whole cycles of the run's second half."""
    t = run.time_s
    start, end = t[0] + 0.5 * (t[-1] - t[0]), t[-1]
    if run.period_s:
        cycles = math.floor((end - start) / run.period_s)
        if cycles >= 1:
            start = end - cycles * run.period_s
    return t >= start


def power_efficiency(run: PreparedRun, channels: Mapping[str, np.ndarray]) -> PowerEfficiency | None:
    """Mean power and efficiency from these channels (measured or predicted); None for
    an open-circuit run or one that lacks voltage and force."""
    if run.load_ohm is None or "force_n" not in channels:
        return None
    m = settled(run)
    if "voltage_v" in channels and "current_a" in channels:
        power = float(np.mean(channels["voltage_v"][m] * channels["current_a"][m]))
    elif "voltage_v" in channels:
        power = float(np.mean(channels["voltage_v"][m] ** 2)) / run.load_ohm
    elif "current_a" in channels:
        power = float(np.mean(channels["current_a"][m] ** 2)) * run.load_ohm
    else:
        return None
    p_in = float(np.mean(channels["force_n"][m] * run.drive[1][run.index][m]))
    return PowerEfficiency(power, power / p_in if p_in > 0 else math.nan)


def held_out_errors(runs: Sequence[PreparedRun], predictions: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, float]:
    """Mean absolute error of mean power (W) and efficiency over these runs."""
    power, eff = [], []
    for run in runs:
        measured = power_efficiency(run, run.measured)
        predicted = power_efficiency(run, predictions[run.run_id])
        if measured is None or predicted is None:
            continue
        power.append(abs(predicted.mean_power_w - measured.mean_power_w))
        eff.append(abs(predicted.efficiency - measured.efficiency))
    return {"mean_power_w": float(np.mean(power)) if power else math.nan,
            "efficiency": float(np.mean(eff)) if eff else math.nan}
