"""Thresholds from a target mean time between false alarms, calibrated on the good cycles.

A threshold is only meaningful through the false alarms it gives: a fixed constant on a
CUSUM gives an alarm every few hours on one rig and never on another. So each statistic's
threshold is set for a target mean time between false alarms T (in cycles: hours x 3600 x
the excitation frequency), shared out evenly among the statistics (the chance that any of
them alarms is at most the sum of theirs: each gets T x their number).

- The CUSUMs' run lengths are found by bootstrap: streams of good cycles drawn with
  replacement (each whitened without itself, whitening.left_out, so as a new cycle would
  be), run through the same statistics as the watch (statistics.py), counting alarms
  with a restart at each, at a ladder of thresholds. The reference's mean is itself
  estimated from the good cycles, and its error is the same for every later cycle: a
  persistent offset, which a CUSUM accumulates. So each stream is also offset by the
  error of a mean re-estimated from a resample of the good cycles (the bootstrap of the
  mean); without it the false alarms came 5-20 times as often as targeted. The mean run length between alarms
  grows exponentially with the threshold (Siegmund's approximation for Page's CUSUM,
  ARL ~ exp(2 k h) / (2 k^2); the same holds for Crosier's), so log ARL is fitted as a
  straight line in h where the bootstrap counts enough alarms, and the line gives the
  threshold of the target: a target of many hours lies far beyond what any affordable
  bootstrap observes directly.
- The chi-squared is memoryless: its threshold is the quantile of a scaled chi-squared
  matched to the left-out good cycles' mean and variance (Satterthwaite), at a tail
  probability of 1 / (T x the number of statistics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from model.watch.statistics import chi_squared, cusum_step, mcusum_step

MIN_ALARMS = 20
"""A rung of the ladder counts when the bootstrap saw at least this many alarms there."""
LADDER = 16
STREAM_CYCLES = 400


@dataclass(frozen=True)
class Thresholds:
    """One action's thresholds: chi-squared, each one-sided CUSUM (2m), the unexplained CUSUM."""

    chi_squared: float
    cusums: np.ndarray = field(repr=False)
    unexplained: float
    cycles_between_false_alarms: float


def calibrate(null_z: np.ndarray, null_directional: np.ndarray, null_residual: np.ndarray, m: int, k: float,
              targets_cycles: tuple[float, ...], seed: int, bootstrap_cycles: int = 200_000) -> tuple[Thresholds, ...]:
    """Thresholds for each target mean time between false alarms (in cycles), from the good
    cycles each whitened without itself: z (n, d), the CUSUMs' inputs along the m
    signatures (n, m) and the unexplained part (n, d), both in their per-cycle noise."""
    n_stats = 2 * m + 2
    rng = np.random.default_rng(seed)
    streams = max(1, bootstrap_cycles // STREAM_CYCLES)
    n = null_z.shape[0]
    draws = rng.integers(0, n, size=(STREAM_CYCLES, streams))
    means = rng.integers(0, n, size=(n, streams))
    along = null_directional[draws] - (null_directional[means].mean(axis=0) - null_directional.mean(axis=0))
    directional = np.concatenate([along, -along], axis=-1)                                  # (L, R, 2m)
    residual = null_residual[draws] - (null_residual[means].mean(axis=0) - null_residual.mean(axis=0))
    cusum_ladders = _ladders(_running_cusum(directional, k))
    cusum_arl = _cusum_arl(directional, k, cusum_ladders)
    unexplained_ladder = _ladders(_running_mcusum(residual, k)[..., None])
    unexplained_arl = _mcusum_arl(residual, k, unexplained_ladder[:, 0])
    chi2 = chi_squared(null_z)
    out = []
    for target in targets_cycles:
        per_stat = target * n_stats
        cusums = np.array([_extrapolated(cusum_ladders[:, j], cusum_arl[:, j], per_stat)
                           for j in range(directional.shape[-1])])
        out.append(Thresholds(_chi_squared_threshold(chi2, per_stat), cusums,
                              _extrapolated(unexplained_ladder[:, 0], unexplained_arl, per_stat), target))
    return tuple(out)


def _running_cusum(x: np.ndarray, k: float) -> np.ndarray:
    """The CUSUMs without restarts over the streams: (L, R, S)."""
    s = np.zeros(x.shape[1:])
    out = np.empty_like(x)
    for t in range(x.shape[0]):
        s = cusum_step(s, x[t], k)
        out[t] = s
    return out


def _running_mcusum(r: np.ndarray, k: float) -> np.ndarray:
    """|S| of the unexplained CUSUM without restarts: (L, R)."""
    s = np.zeros(r.shape[1:])
    out = np.empty(r.shape[:2])
    for t in range(r.shape[0]):
        s = mcusum_step(s, r[t], k)
        out[t] = np.linalg.norm(s, axis=-1)
    return out


def _ladders(running: np.ndarray) -> np.ndarray:
    """(LADDER, S): thresholds from the median of each statistic to beyond its largest value."""
    flat = running.reshape(-1, running.shape[-1])
    low, high = np.quantile(flat, 0.5, axis=0), flat.max(axis=0)
    return np.linspace(low, np.maximum(high, low + 1e-9), LADDER)


def _cusum_arl(x: np.ndarray, k: float, ladders: np.ndarray) -> np.ndarray:
    """(LADDER, S) mean cycles between alarms with a restart at each, at each rung."""
    s = np.zeros(x.shape[1:] + (LADDER,))
    alarms = np.zeros(s.shape)
    h = ladders.T[None]                                        # (1, S, LADDER)
    for t in range(x.shape[0]):
        s = cusum_step(s, x[t][..., None], k)
        hit = s > h
        alarms += hit
        s = np.where(hit, 0.0, s)
    return _arl(alarms.sum(axis=0).T, x.shape[0] * x.shape[1])


def _mcusum_arl(r: np.ndarray, k: float, ladder: np.ndarray) -> np.ndarray:
    s = np.zeros((r.shape[1], LADDER, r.shape[2]))
    alarms = np.zeros((r.shape[1], LADDER))
    for t in range(r.shape[0]):
        s = mcusum_step(s, r[t][:, None, :], k)
        hit = np.linalg.norm(s, axis=-1) > ladder[None]
        alarms += hit
        s = np.where(hit[..., None], 0.0, s)
    return _arl(alarms.sum(axis=0), r.shape[0] * r.shape[1])


def _arl(alarms: np.ndarray, cycles: int) -> np.ndarray:
    """Cycles per alarm where enough were seen, NaN elsewhere."""
    return np.where(alarms >= MIN_ALARMS, cycles / np.maximum(alarms, 1), np.nan)


def _extrapolated(ladder: np.ndarray, arl: np.ndarray, target: float) -> float:
    """The threshold whose mean run length is target, on the straight line of log ARL in h
    through the upper half of the rungs measured."""
    ok = np.isfinite(arl) & (arl > 1.0)
    h, log_arl = ladder[ok], np.log(arl[ok])
    if h.size < 3:
        raise ValueError("the bootstrap saw too few alarms to calibrate a threshold: give more good cycles")
    upper = slice(h.size // 2, None) if h.size >= 6 else slice(None)
    slope, intercept = np.polyfit(h[upper], log_arl[upper], 1)
    if not slope > 0:
        raise ValueError("the bootstrap's run lengths do not grow with the threshold: the good cycles are not steady")
    return float((math.log(target) - intercept) / slope)


def _chi_squared_threshold(chi2: np.ndarray, target: float) -> float:
    mean, variance = float(np.mean(chi2)), float(np.var(chi2, ddof=1))
    scale, dof = variance / (2.0 * mean), 2.0 * mean ** 2 / variance
    return float(scale * stats.chi2.isf(1.0 / target, dof))
