"""What the simulation gets wrong, per run and channel.

- NRMSE: RMS of measured minus predicted over the measured range (max - min), as
  model/comparison/convention.py defines it for every comparison in regen.
- bias: the mean of measured minus predicted, in the channel's unit and as a fraction of
  the range.
- phase lag: the shift of the prediction that best aligns it with the measurement, in
  the least-squares sense with the mean difference removed (a cross-correlation would
  peak at the edge of a start-up ramp, a least-squares shift does not), refined by a
  parabola through the minimum; positive when the measurement lags the prediction.
- cycle-averaged residual: measured minus predicted folded on the excitation period and
  averaged over the run's whole cycles, in phase bins (periodic runs only).
- condition dependence: for each channel, the least-squares slope of the per-run bias
  (fraction of range) against each condition that varies across the runs (load,
  accumulator, frequency, amplitude), with its correlation coefficient.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model import comparison
from model.comparison.grid import PreparedRun

MAX_LAG_S = 0.05
PHASE_BINS = 50
CONDITIONS = ("load_ohm", "accumulator_l", "frequency_hz", "amplitude_m")


@dataclass(frozen=True)
class ChannelMetrics:
    nrmse: float
    bias: float
    """Mean of measured - predicted, in the channel's unit."""
    bias_fraction: float
    phase_lag_s: float
    noise_nrmse: float
    """The noise's standard deviation over the range: the NRMSE a perfect model would have."""


def channel_metrics(run: PreparedRun, predicted: Mapping[str, np.ndarray]) -> dict[str, ChannelMetrics]:
    """Every compared channel's metrics for one run."""
    out = {}
    for c in run.channels:
        e = comparison.residual(run.measured[c], predicted[c])
        scale = run.scale[c]
        out[c] = ChannelMetrics(
            nrmse=comparison.nrmse(run.measured[c], predicted[c], scale), bias=float(np.mean(e)),
            bias_fraction=float(np.mean(e) / scale),
            phase_lag_s=phase_lag_s(run.measured[c], predicted[c], run.rate_hz),
            noise_nrmse=run.noise_std[c] / scale,
        )
    return out


def phase_lag_s(measured: np.ndarray, predicted: np.ndarray, rate_hz: float, max_lag_s: float = MAX_LAG_S) -> float:
    """Delay of the measurement behind the prediction (s): the least-squares shift."""
    k_max = min(int(max_lag_s * rate_hz), measured.size // 4)
    if k_max < 1:
        return 0.0
    lags = np.arange(-k_max, k_max + 1)
    misfit = np.array([_misfit(measured, predicted, int(k)) for k in lags])
    i = int(np.argmin(misfit))
    shift = float(lags[i])
    if 0 < i < lags.size - 1:
        a, b, c = misfit[i - 1], misfit[i], misfit[i + 1]
        curvature = a - 2 * b + c
        if curvature > 0:
            shift += 0.5 * (a - c) / curvature
    return shift / rate_hz


def _misfit(m: np.ndarray, p: np.ndarray, k: int) -> float:
    """Variance of m[t] - p[t - k] over the overlap."""
    d = m[k:] - p[:m.size - k] if k >= 0 else m[:k] - p[-k:]
    return float(np.var(d))


def cycle_residual(run: PreparedRun, predicted: Mapping[str, np.ndarray],
                   bins: int = PHASE_BINS) -> dict[str, np.ndarray] | None:
    """Residual per phase bin over whole cycles (None for a run without a period)."""
    period = run.period_s
    if not period:
        return None
    t = run.time_s
    whole = t < t[0] + math.floor((t[-1] - t[0]) / period) * period
    if not np.any(whole):
        return None
    phase_bin = np.minimum(((t[whole] % period) / period * bins).astype(int), bins - 1)
    counts = np.bincount(phase_bin, minlength=bins)
    out = {}
    for c in run.channels:
        e = (run.measured[c] - predicted[c])[whole]
        sums = np.bincount(phase_bin, weights=e, minlength=bins)
        out[c] = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return out


@dataclass(frozen=True)
class Trend:
    condition: str
    slope: float
    """Bias fraction per unit of the condition."""
    correlation: float
    runs: int


def condition_dependence(runs: Sequence[PreparedRun],
                         metrics: Mapping[str, Mapping[str, ChannelMetrics]]) -> dict[str, list[Trend]]:
    """Channel -> trends of its bias against each condition that varies over the runs."""
    out: dict[str, list[Trend]] = {}
    channels = sorted({c for run in runs for c in run.channels})
    for c in channels:
        trends = []
        for cond in CONDITIONS:
            pairs = [(float(level), metrics[run.run_id][c].bias_fraction) for run in runs
                     if c in run.channels and (level := run.conditions()[cond]) is not None]
            trend = _trend(cond, pairs)
            if trend:
                trends.append(trend)
        out[c] = trends
    return out


def _trend(condition: str, pairs: list[tuple[float, float]]) -> Trend | None:
    if len(pairs) < 3:
        return None
    x, y = (np.array(v, dtype=float) for v in zip(*pairs))
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    slope = float(np.polyfit(x, y, 1)[0])
    return Trend(condition, slope, float(np.corrcoef(x, y)[0, 1]), len(pairs))
