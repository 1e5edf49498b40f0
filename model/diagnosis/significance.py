"""Does one model predict held-out runs better than another, beyond measurement noise and
beyond model discrepancy?

Two tests, both one-sided, both on the held-out runs; a candidate must pass both.

**Against measurement noise.** Measured y = s + n with white noise n of standard deviation
sigma (model/comparison/noise.py). Model A predicts a, model B predicts b = a + delta. The
drop in the sum of squared errors,

    D = sum (y - a)^2 - sum (y - b)^2 = 2 (s - a).delta - |delta|^2 + 2 n.delta,

has noise part 2 n.delta ~ N(0, 4 sigma^2 |delta|^2). If B were no better than A on the
true signal, D / (2 sigma |delta|) would be standard normal. Summed over held-out runs and
channels with the NRMSE weights w = 1/(N range^2) (model/comparison/grid.py),
z = sum w D / sqrt(sum w^2 4 sigma^2 |delta|^2).

**Against model discrepancy.** When neither model is the rig, the error is dominated by
model-form error, correlated over a whole cycle, and every candidate beats white noise by
a z in the hundreds. The second test therefore treats held-out *units* as the
observations: each stroke (half an excitation cycle: the chambers swap delivering and
refilling at each reversal, so a stroke is the hydraulics' own unit) of a held-out run
(blocks of ``BLOCK_S`` for a run without a period; a trailing part shorter than half a
unit joins the one before).
Per unit k, with E the unit's weighted squared error (sum over its samples and channels of
w (y - model)^2), r_k = 1 - E_B,k / E_A,k, the share of that stroke's error B removes. It
is scale-free, so a start-up stroke with ten times the error of a settled one does not
outweigh it, and bounded by 1, so a stroke B happens to fit to the noise floor cannot
outweigh several it makes worse (a log ratio would let it). The units are paired (both models on the same stroke) and close to independent (the shaft's memory, J_t over its damping, 0.2-0.4 s, is of the order of a
stroke at 1 Hz: neighbouring strokes are somewhat correlated, which the false-positive
rate measured on null variants includes), so
under "B is no better than A" the r_k scatter around 0 or below: the statistic is the paired
Student t = mean(r) / (sd(r) / sqrt(K)) with K - 1 degrees of freedom, and its one-sided
p-value, which must be below ``ALPHA_UNITS`` / tests. A candidate that absorbs model error
on some strokes and adds it on others has r_k of both signs and fails, however large its
z. The family-wise level is 5 % here (1 % against the noise): a held-out set has few
strokes (two 2 s runs at 1 Hz have 8), and relevance and the balances guard the claim too;
the tests measure the false-positive rate on null rig variants (docs/diagnosis.md).

Beating both is necessary, not sufficient: a model can be significantly better by a hair.
A finding must also be relevant: cut the weighted held-out error (sum of NRMSE^2) by at
least ``MIN_RELATIVE_GAIN`` of itself, and some channel's held-out NRMSE (RMS over the
runs) by at least ``MIN_NOISE_DROP`` times that channel's noise NRMSE: less is within the
scatter of the measurement itself, below what an engineer reads off a plot. (An earlier
floor of 0.3 % of range guarded against the simulated rig's own integration error; the rig
now integrates at rtol 1e-6, below the noise.) Bonferroni over the candidates of a round:
p < ``ALPHA`` / tests for each test.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm
from scipy.stats import t as student_t

from model.comparison.grid import PreparedRun

ALPHA = 0.01
"""Family-wise significance level against the noise; divided among the candidates tested together."""
ALPHA_UNITS = 0.05
"""Family-wise significance level against model discrepancy (paired t over held-out strokes)."""
MIN_RELATIVE_GAIN = 0.2
MIN_NOISE_DROP = 1.0
"""Least drop of some channel's held-out NRMSE, in multiples of its noise NRMSE."""
BLOCK_S = 1.0
"""Unit length for a run without an excitation period."""

Predictions = Mapping[str, Mapping[str, np.ndarray]]
"""run_id -> channel -> prediction at the compared samples."""


@dataclass(frozen=True)
class Comparison:
    z: float
    """Against white measurement noise."""
    p_noise: float
    t_units: float
    """Paired t over held-out units (strokes): against model discrepancy."""
    p_units: float
    units: int
    units_improved: int
    relative_gain: float
    """1 - (weighted held-out error of B) / (that of A)."""
    runs_improved: int
    runs: int
    nrmse_drop: float
    """The drop of held-out NRMSE (RMS over the runs) of the channel that drops most against its noise."""
    noise_drop: float
    """That drop in multiples of the channel's noise NRMSE."""

    @property
    def p_value(self) -> float:
        """The larger of the two tests' p-values."""
        return max(self.p_noise, self.p_units)

    def significant(self, tests: int = 1) -> bool:
        """Beats the noise and the discrepancy (Bonferroni over ``tests``) and is relevant."""
        tests = max(tests, 1)
        return (self.p_noise < ALPHA / tests and self.p_units < ALPHA_UNITS / tests
                and self.relative_gain >= MIN_RELATIVE_GAIN and self.noise_drop >= MIN_NOISE_DROP)


def compare(runs: Sequence[PreparedRun], a: Predictions, b: Predictions) -> Comparison:
    """Model B against model A on these runs."""
    drop = var = error_a = 0.0
    improved = 0
    ratios: list[float] = []
    squares: dict[str, list[tuple[float, float]]] = {}
    noise: dict[str, list[float]] = {}
    for run in runs:
        square_a, square_b = np.zeros(run.index.size), np.zeros(run.index.size)
        for c in run.channels:
            w = run.weight(c)
            ea = run.measured[c] - a[run.run_id][c]
            eb = run.measured[c] - b[run.run_id][c]
            delta = b[run.run_id][c] - a[run.run_id][c]
            square_a += w * ea * ea
            square_b += w * eb * eb
            var += w * w * 4.0 * run.noise_std[c] ** 2 * float(delta @ delta)
            error_a += w * float(ea @ ea)
            squares.setdefault(c, []).append((w * float(ea @ ea), w * float(eb @ eb)))
            noise.setdefault(c, []).append((run.noise_std[c] / run.scale[c]) ** 2)
        ratios += [_share_removed(float(square_a[u].sum()), float(square_b[u].sum())) for u in units(run)]
        run_drop = float(square_a.sum() - square_b.sum())
        drop += run_drop
        improved += run_drop > 0
    z = drop / math.sqrt(var) if var > 0 else 0.0
    t_units, p_units = paired_t(np.array(ratios))
    nrmse_drop, noise_drop = _largest_drop(squares, noise)
    return Comparison(z=z, p_noise=float(norm.sf(z)), t_units=t_units, p_units=p_units, units=len(ratios),
                      units_improved=int(sum(r > 0 for r in ratios)),
                      relative_gain=drop / error_a if error_a > 0 else 0.0,
                      runs_improved=improved, runs=len(runs), nrmse_drop=nrmse_drop,
                      noise_drop=noise_drop)


def units(run: PreparedRun) -> list[slice]:
    """The run's compared samples cut into strokes, half excitation cycles (or ``BLOCK_S``
    blocks)."""
    t = run.time_s
    length = 0.5 * run.period_s if run.period_s else BLOCK_S
    k = np.floor((t - t[0]) / length).astype(int)
    count = int(k[-1]) + 1
    if count > 1 and (t[-1] - t[0]) - (count - 1) * length < 0.5 * length:
        k = np.minimum(k, count - 2)
        count -= 1
    bounds = np.searchsorted(k, np.arange(count + 1))
    return [slice(int(bounds[i]), int(bounds[i + 1])) for i in range(count)]


def _share_removed(error_a: float, error_b: float) -> float:
    return 1.0 - error_b / error_a if error_a > 0 else 0.0


def paired_t(differences: np.ndarray) -> tuple[float, float]:
    """One-sided paired t of "the mean difference is > 0", and its p-value."""
    n = differences.size
    if n < 2:
        return 0.0, 1.0
    sd = float(np.std(differences, ddof=1))
    mean = float(np.mean(differences))
    if sd == 0.0:
        return (math.inf, 0.0) if mean > 0 else (0.0, 1.0)
    t = mean / (sd / math.sqrt(n))
    return t, float(student_t.sf(t, n - 1))


def _largest_drop(squares: Mapping[str, list[tuple[float, float]]],
                  noise: Mapping[str, list[float]]) -> tuple[float, float]:
    """(drop, drop / noise NRMSE) of the channel whose RMS-over-runs NRMSE (NRMSE^2 = w SSE)
    drops most against its noise NRMSE."""
    best = (0.0, 0.0)
    for c, v in squares.items():
        drop = math.sqrt(np.mean([a for a, _ in v])) - math.sqrt(np.mean([b for _, b in v]))
        floor = math.sqrt(np.mean(noise[c]))
        ratio = drop / floor if floor > 0 else 0.0
        if ratio > best[1]:
            best = (drop, ratio)
    return best
