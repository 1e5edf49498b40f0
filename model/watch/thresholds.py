"""Thresholds from a target mean time between false alarms, calibrated on the good cycles.

A threshold is only meaningful through the false alarms it gives: a fixed constant on a
CUSUM gives an alarm every few hours on one rig and never on another. So each statistic's
threshold is set for a target mean time between false alarms T (in cycles: hours x 3600 x
the excitation frequency), shared out evenly among the statistics (the chance that any of
them alarms is at most the sum of theirs: each gets T x their number).

The CUSUMs. Each steps by an input x (statistics.py) of unit spread over the good cycles,
each whitened without itself (whitening.left_out), as a new cycle would be. The
reference's mean is estimated from those same cycles, and its error is the same for
every later cycle: a persistent offset, which a CUSUM accumulates (with 60 good cycles a
typical offset is 0.13 of the per-cycle noise, and an offset of 0.3 takes the mean time
between alarms of a threshold set for 100 hours down to a few thousand cycles). So the
offsets are drawn by bootstrap (the mean of a resample of the good cycles, less theirs),
and the false-alarm rate of a threshold h is the mean over them of 1 / ARL(h; offset),
with Siegmund's approximation of the mean run length of Page's CUSUM for increments of
mean mu and spread sigma (Siegmund, Sequential Analysis, Springer 1985, Sec. X.2):
ARL = (exp(-2 mu b / sigma^2) + 2 mu b / sigma^2 - 1) / (2 mu^2 / sigma^2), b = h + 1.166 sigma.
A cycle's features are means over a thousand samples, so the increments are near normal;
a bootstrap of run lengths cannot reach a target of many hours, and a straight line of
log ARL through the thresholds it can reach, tried first, under-rated the mixture of
offsets: the stops came 100 times too often.

The chi-squared is memoryless: its threshold is the quantile of a scaled chi-squared
matched to the left-out good cycles' mean and variance (Satterthwaite), at a tail
probability of 1 / (T x the number of statistics).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import stats

OFFSET_DRAWS = 2000
SIEGMUND_CORRECTION = 1.166
"""2 x 0.583: the mean overshoot of a normal random walk over a boundary, per unit spread."""


@dataclass(frozen=True)
class Thresholds:
    """One action's thresholds: chi-squared, each one-sided CUSUM (2m), the unexplained CUSUM."""

    chi_squared: float
    cusums: np.ndarray = field(repr=False)
    unexplained: float
    cycles_between_false_alarms: float


def calibrate(null_chi2: np.ndarray, null_directional: np.ndarray, null_unexplained: np.ndarray, k: float,
              k_unexplained: float, targets_cycles: tuple[float, ...], seed: int) -> tuple[Thresholds, ...]:
    """Thresholds for each target mean time between false alarms (in cycles), from the good
    cycles each whitened without itself: their chi-squared (n,), the CUSUMs' inputs along
    the m signatures (n, m) and the unexplained CUSUM's input (n,)."""
    n, m = null_directional.shape
    n_stats = 2 * m + 2
    rng = np.random.default_rng(seed)
    resamples = rng.integers(0, n, size=(OFFSET_DRAWS, n))
    along = null_directional[resamples].mean(axis=1) - null_directional.mean(axis=0)     # (draws, m)
    rest = null_unexplained[resamples].mean(axis=1) - null_unexplained.mean(axis=0)       # (draws,)
    spread = np.std(null_directional, axis=0)
    rest_spread = float(np.std(null_unexplained))
    means = np.concatenate([along, -along], axis=1) - k                                 # (draws, 2m)
    rest_means = float(np.mean(null_unexplained)) + rest - k_unexplained
    out = []
    for target in targets_cycles:
        per_stat = target * n_stats
        cusums = np.array([_threshold(means[:, j], float(np.tile(spread, 2)[j]), per_stat) for j in range(2 * m)])
        out.append(Thresholds(_chi_squared_threshold(null_chi2, per_stat), cusums,
                              _threshold(rest_means, rest_spread, per_stat), target))
    return tuple(out)


def siegmund_arl(h: float, mu: np.ndarray, sigma: float) -> np.ndarray:
    """Mean run length of Page's CUSUM max(0, S + x) to h, increments x of mean mu, spread sigma."""
    b = (h + SIEGMUND_CORRECTION * sigma) / sigma
    m = np.asarray(mu, dtype=float) / sigma
    small = np.abs(m) < 1e-9
    safe = np.where(small, 1.0, m)
    with np.errstate(over="ignore"):
        arl = (np.exp(-2.0 * safe * b) + 2.0 * safe * b - 1.0) / (2.0 * safe ** 2)
    return np.where(small, b ** 2, arl)


def _threshold(means: np.ndarray, sigma: float, target: float) -> float:
    """The h whose false-alarm rate, averaged over the offsets' draws, is 1 / target."""
    def rate(h: float) -> float:
        return float(np.mean(1.0 / siegmund_arl(h, means, sigma)))

    low, high = 0.0, sigma
    while rate(high) > 1.0 / target:
        low, high = high, 2.0 * high
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if rate(mid) > 1.0 / target else (low, mid)
    return high


def _chi_squared_threshold(chi2: np.ndarray, target: float) -> float:
    mean, variance = float(np.mean(chi2)), float(np.var(chi2, ddof=1))
    scale, dof = variance / (2.0 * mean), 2.0 * mean ** 2 / variance
    return float(scale * stats.chi2.isf(1.0 / target, dof))
