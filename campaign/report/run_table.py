"""The numbers of the report's per-run table, measured beside predicted, over the
comparison window (the settled whole cycles, campaign/report/run_comparison.py).

NRMSE of a channel: model/comparison/convention.py's, the one regen uses everywhere (residual =
measured - predicted, RMS over the measured range max - min), over the window,

    NRMSE = sqrt(mean((y_meas - y_pred)^2)) / (max(y_meas) - min(y_meas)).

It is 0 for a perfect prediction and about 0.3 for a prediction that is right on average
but misses the ripple. A channel whose measured range is below FLAT_FRACTION of its
sensor's full scale (daq/channels.py; e.g. the current of an open-circuit run) has no
range to normalise by: its NRMSE is None.

Mean regenerated power: mean(U^2 / R_L) (Eq 30). Efficiency: mean power over mean input
power mean(F v) (Eq 31 with Eq 7 as F v), v from the filtered displacement.
Peak forces: the largest compression (+) and extension (-) force. eta_v: the Fig 18
pipeline (model.etav.measured_volumetric_efficiency) applied alike to the measured and
to the predicted displacement and speed.
"""

from __future__ import annotations

import math

import numpy as np

from campaign.report.run_comparison import POWER, Comparison
from daq.channels import CHANNEL_BY_NAME
from model import comparison
from model.etav import measured_volumetric_efficiency
from model.identification.records import reduce_run
from model.parameters import ParameterSet

FLAT_FRACTION = 1e-3
POWER_FULL_SCALE_W = 2450.0
"""The generator's rating (Table 1): the full scale of the derived power channel."""


def nrmse(measured: np.ndarray, predicted: np.ndarray, full_scale: float) -> float | None:
    """RMS error over the measured range (the module's definition); None when flat."""
    span = comparison.measured_range(measured)
    if span < FLAT_FRACTION * full_scale:
        return None
    return comparison.nrmse(measured, predicted, span)


def full_scale(channel: str) -> float:
    if channel == POWER:
        return POWER_FULL_SCALE_W
    c = CHANNEL_BY_NAME[channel]
    return c.high - c.low


def run_metrics(c: Comparison, params: ParameterSet) -> dict:
    """One row of the per-run table (and of metrics.json's runs)."""
    w = c.window
    pair = lambda f: {"measured": f(c.measured), "predicted": f(c.predicted)}  # noqa: E731
    return {
        "run_id": c.run_id,
        "kind": c.kind,
        "conditions": c.conditions,
        "window_s": list(c.window_s),
        "nrmse": {ch: nrmse(c.measured[ch][w], c.predicted[ch][w], full_scale(ch)) for ch in c.channels},
        "mean_power_w": pair(lambda s: _mean(c, s[POWER]) if POWER in s else None),
        "efficiency": pair(lambda s: _efficiency(c, s)),
        "peak_force_compression_n": pair(lambda s: float(max(s["force_n"][w].max(), 0.0)) if "force_n" in s else None),
        "peak_force_extension_n": pair(lambda s: float(max(-s["force_n"][w].min(), 0.0)) if "force_n" in s else None),
        "eta_v": pair(lambda s: _eta_v(c, s, params)),
    }


def _mean(c: Comparison, values: np.ndarray) -> float:
    """Time average over the window's whole cycles."""
    t = c.time_s[c.window]
    return float(np.trapezoid(values[c.window], t) / (t[-1] - t[0]))


def _efficiency(c: Comparison, series: dict[str, np.ndarray]) -> float | None:
    if POWER not in series or "force_n" not in series:
        return None
    power_in = _mean(c, series["force_n"] * series["velocity_m_s"])
    return _mean(c, series[POWER]) / power_in if power_in > 0 else math.nan


def _eta_v(c: Comparison, series: dict[str, np.ndarray], params: ParameterSet) -> float:
    record = reduce_run(
        c.run_id, c.kind, c.sample_rate_hz,
        {"displacement_m": series["displacement_m"], "speed_rad_s": series["speed_rad_s"]},
        t0_s=float(c.time_s[0]), load_ohm=c.load_ohm, frequency_hz=1.0 / c.period_s,
        accumulator_l=c.accumulator_l,
    )
    return measured_volumetric_efficiency(record, a_cap_m2=params["a_cap_m2"], a_rod_m2=params["a_rod_m2"],
                                          d_m_m3_rev=params["d_m_m3_rev"]).eta_v
