"""Does one model predict held-out runs better than another, beyond measurement noise?

Measured y = s + n with white noise n of standard deviation sigma (model/diagnosis/noise.py).
Model A predicts a, model B predicts b = a + delta. The drop in the sum of squared errors,

    D = sum (y - a)^2 - sum (y - b)^2 = 2 (s - a).delta - |delta|^2 + 2 n.delta,

has noise part 2 n.delta ~ N(0, 4 sigma^2 |delta|^2). If B were no better than A on the
true signal (the first two terms summing to 0), D / (2 sigma |delta|) would be a standard
normal variable. Summed over held-out runs and channels with the NRMSE weights w = 1/(N
range^2) (model/diagnosis/comparison.py), z = sum w D / sqrt(sum w^2 4 sigma^2 |delta|^2)
is the statistic; its one-sided p-value says how likely noise alone would make B look this
much better. The candidates are fitted on other runs, so a candidate that only fits the
training runs' noise does worse, not better, on these.

Beating the noise is necessary, not sufficient: with 10^4 samples per channel, a model
can be significantly better by a hair. A finding must also be relevant: cut the weighted
held-out error (sum of NRMSE^2) by at least ``MIN_RELATIVE_GAIN`` of itself, and some
channel's held-out NRMSE (RMS over the runs) by at least ``MIN_NRMSE_GAIN``, 0.3 % of its
range: less than that is below what a test engineer reads off a plot, and within what a
simulated rig's own integration error (0.2-0.4 % of speed at the model's default
tolerance) lets a wrong extension absorb.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from model.diagnosis.comparison import PreparedRun

ALPHA = 0.01
"""Family-wise significance level; divided among the candidates tested together."""
MIN_RELATIVE_GAIN = 0.2
MIN_NRMSE_GAIN = 0.003

Predictions = Mapping[str, Mapping[str, np.ndarray]]
"""run_id -> channel -> prediction at the compared samples."""


@dataclass(frozen=True)
class Comparison:
    z: float
    p_value: float
    relative_gain: float
    """1 - (weighted held-out error of B) / (that of A)."""
    runs_improved: int
    runs: int
    nrmse_drop: float
    """The largest drop of a channel's held-out NRMSE (RMS over the runs)."""

    def significant(self, tests: int = 1) -> bool:
        """Beats the noise (Bonferroni over ``tests``) and is relevant."""
        return (self.p_value < ALPHA / max(tests, 1) and self.relative_gain >= MIN_RELATIVE_GAIN
                and self.nrmse_drop >= MIN_NRMSE_GAIN)


def compare(runs: Sequence[PreparedRun], a: Predictions, b: Predictions) -> Comparison:
    """Model B against model A on these runs."""
    drop = var = error_a = 0.0
    improved = 0
    squares: dict[str, list[tuple[float, float]]] = {}
    for run in runs:
        run_drop = 0.0
        for c in run.channels:
            w = run.weight(c)
            ea = run.measured[c] - a[run.run_id][c]
            eb = run.measured[c] - b[run.run_id][c]
            delta = b[run.run_id][c] - a[run.run_id][c]
            d = float(ea @ ea - eb @ eb)
            run_drop += w * d
            var += w * w * 4.0 * run.noise_std[c] ** 2 * float(delta @ delta)
            error_a += w * float(ea @ ea)
            squares.setdefault(c, []).append((w * float(ea @ ea), w * float(eb @ eb)))
        drop += run_drop
        improved += run_drop > 0
    z = drop / math.sqrt(var) if var > 0 else 0.0
    return Comparison(z=z, p_value=float(norm.sf(z)), relative_gain=drop / error_a if error_a > 0 else 0.0,
                      runs_improved=improved, runs=len(runs), nrmse_drop=_largest_drop(squares))


def _largest_drop(squares: Mapping[str, list[tuple[float, float]]]) -> float:
    """Largest drop over channels of the RMS over runs of NRMSE (NRMSE^2 = w SSE)."""
    drops = [math.sqrt(np.mean([a for a, _ in v])) - math.sqrt(np.mean([b for _, b in v])) for v in squares.values()]
    return max(drops, default=0.0)
