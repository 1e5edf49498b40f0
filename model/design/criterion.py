"""The discrimination criterion: how far a run tells two rivals apart (Box and Hill 1967;
Buzzi-Ferraris and Forzatti 1983).

For rivals i and j, each calibrated on the archive, predicting a run's features y_i, y_j
(features.py: each compared channel's cycle-averaged waveform), the statistic is

    T_ij = (y_i - y_j)^T (2 V + W_i + W_j)^-1 (y_i - y_j)

with V the spread of one observation of a feature about what a rival predicts: the
measurement noise of its channel (sigma_c^2) and the model-form scatter the diagnosis
measured on held-out runs (s_c^2: the final model's held-out error beyond the noise, which
is systematic and so not averaged away over a cycle), and W_k = J_k C_k J_k^T the spread of
rival k's prediction from its own parameter uncertainty, C_k the covariance the archive left
(diagonal: the diagnosis reports intervals, not correlations, so W_k is the larger; the
criterion errs towards "not separated"), propagated through the exact sensitivities J_k.
2 V counts the noise of the observation against both rivals (Buzzi-Ferraris' form). Runs
are independent, so a design's T is the sum of its runs'. A pair counts as separated when
T >= ``T_SEPARATED``: the rivals' difference is five of its own standard deviations
(sqrt(T), "the separation in noise units" of the proposal).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.design.features import Features

T_SEPARATED = 25.0
"""sqrt(T) = 5: the difference of two rivals' predictions five times its own spread."""


@dataclass(frozen=True)
class NoiseModel:
    """Per channel (SI): the measurement noise of one sample and the model-form scatter
    left on held-out runs (the final model's held-out RMS error beyond the noise)."""

    noise_std: Mapping[str, float]
    form_std: Mapping[str, float]

    def variance(self, channel: str) -> float:
        return self.noise_std[channel] ** 2 + self.form_std.get(channel, 0.0) ** 2


def discrimination(a: Features, b: Features, noise: NoiseModel, mask: np.ndarray | None = None) -> float:
    """T_ab over the features (those of mask only, if given); 0 where a prediction or its
    slopes are not finite (a simulation or its sensitivities diverged)."""
    if mask is None:
        mask = np.ones(a.values.size, dtype=bool)
    delta = (a.values - b.values)[mask]
    if delta.size == 0 or not np.all(np.isfinite(delta)):
        return 0.0
    v = np.array([noise.variance(c) for c in np.array(a.channels)[mask]])
    spread = np.diag(2.0 * v) + a.covariance()[np.ix_(mask, mask)] + b.covariance()[np.ix_(mask, mask)]
    if not np.all(np.isfinite(spread)):
        return 0.0  # a rival's sensitivities diverged on this run: it separates nothing we can vouch for
    return float(delta @ np.linalg.solve(spread, delta))


def by_channel(a: Features, b: Features, noise: NoiseModel, channels: Sequence[str]) -> dict[str, float]:
    """T_ab of each of these channels alone: where two rivals differ."""
    return {c: discrimination(a, b, noise, a.of([c])) for c in channels}


def separation(t: float) -> float:
    """sqrt(T): the rivals' difference in units of its own standard deviation."""
    return math.sqrt(max(t, 0.0))
