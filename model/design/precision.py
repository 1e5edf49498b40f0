"""Once the rivals are separated: runs that shrink what each rival still leaves poorly
determined, with what is left of the budget.

A value is poorly determined when the archive left its 95 % interval wider than
``POORLY_DETERMINED`` of its value (features.Rival.std, the interval / 3.92). A run's
information on a rival's values is J^T V^-1 J (features.py's slopes J; V the criterion's
observation spread, noise and model-form scatter, criterion.py); added to the archive's,
diag(1/std^2), it gives the posterior covariance. A design's precision value is, summed
over the rivals and their poorly determined values, the share of each one's variance it
removes. Runs are added greedily by that value per second of cost while they fit the
budget and each removes at least ``MIN_GAIN`` more.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from model.design.candidates import CandidateRun
from model.design.criterion import NoiseModel
from model.design.features import Features
from model.design.greedy import Budget

POORLY_DETERMINED = 0.1
"""A 95 % half-width above 10 % of the value."""
MIN_GAIN = 0.2
"""A run must remove at least a fifth of a value's variance (summed over the values) to be
worth its time: at 1 % the first bench seed spent a 10 min budget on 38 runs, each shaving
the wide open values (valve leakage, switch-on band) a little."""


def poorly_determined(f: Features, values: Mapping[str, float]) -> np.ndarray:
    """Mask of the features' parameters the archive left poorly determined."""
    half = 1.959964 * f.std
    scale = np.array([abs(values[p]) for p in f.parameters])
    return half > POORLY_DETERMINED * np.where(scale > 0, scale, np.inf)


def information(f: Features, noise: NoiseModel, channels: Sequence[str]) -> np.ndarray:
    """J^T V^-1 J of one run over these channels' features, (P, P)."""
    mask = f.of(channels)
    j = f.jacobian[mask]
    v = np.array([noise.variance(c) for c in np.array(f.channels)[mask]])
    return j.T @ (j / v[:, None])


def removed(prior_std: np.ndarray, info: np.ndarray, poorly: np.ndarray) -> float:
    """Sum over the poorly determined values of the share of their variance removed."""
    if not poorly.any():
        return 0.0
    posterior = np.linalg.inv(np.diag(1.0 / prior_std ** 2) + info)
    return float(np.sum(1.0 - np.diag(posterior)[poorly] / prior_std[poorly] ** 2))


def select_for_precision(candidates: Sequence[CandidateRun], infos: Sequence[Sequence[np.ndarray]],
                         priors: Sequence[tuple[np.ndarray, np.ndarray]], chosen: Sequence[int],
                         budget: Budget) -> list[int]:
    """Further candidates (indices) after chosen. infos[k][r]: candidate k's information on
    rival r; priors[r]: (rival r's prior std, its poorly determined mask)."""
    design = list(chosen)

    def value(ks: Sequence[int]) -> float:
        return sum(removed(std, sum((infos[k][r] for k in ks), np.zeros((std.size, std.size))), poorly)
                   for r, (std, poorly) in enumerate(priors))

    added: list[int] = []
    while True:
        now, cost = value(design), budget.cost_s([candidates[k] for k in design])
        best, best_rate = None, 0.0
        for k in range(len(candidates)):
            if k in design:
                continue
            extra = budget.cost_s([candidates[i] for i in [*design, k]])
            gain = value([*design, k]) - now
            if extra <= budget.budget_s and gain >= MIN_GAIN and gain / (extra - cost) > best_rate:
                best, best_rate = k, gain / (extra - cost)
        if best is None:
            return added
        design.append(best)
        added.append(best)
