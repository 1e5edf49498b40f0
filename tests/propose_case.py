"""Rivals for the design's tests and bench: a confounded pair made the way the diagnosis
makes one, a cause hidden in one rival and another mechanism calibrated to its prediction
of the archive's runs (least squares on the criterion's features, weighted by the noise),
and the criterion's noise model from the simulated rig's noise (tests/diagnose_rig.py)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares

from model.design.candidates import CandidateRun
from model.design.criterion import NoiseModel
from model.design.features import Features, Rival, predict_features
from model.parameters import ParameterSet
from tests.diagnose_rig import noise_std

MODEL_FORM_SHARE = 0.5
"""The model-form scatter the tests give the criterion, as a share of each channel's noise
(a calibrated model at 1.1-1.3x the noise has 0.46-0.83x left beyond it)."""
CALIBRATION_SPAN = 0.5
"""A calibrated value moves within +-50 % of its start (a back pressure from 0 up to 3 bar)."""


def noise_model(channels: Sequence[str]) -> NoiseModel:
    noise = {c: v for c, v in noise_std().items() if c in channels}
    return NoiseModel(noise, {c: MODEL_FORM_SHARE * v for c, v in noise.items()})


def calibrated(params: ParameterSet, names: Sequence[str], runs: Sequence[CandidateRun],
               targets: Sequence[Features], channels: Sequence[str], noise: NoiseModel) -> ParameterSet:
    """params with names fitted to the targets' features of these runs (the archive)."""
    x0 = np.array([params[n] for n in names])
    scale = np.array([abs(v) if v else 1e5 for v in x0])
    lower = np.where(x0 > 0, (1 - CALIBRATION_SPAN) * x0, 0.0) / scale
    upper = np.where(x0 > 0, (1 + CALIBRATION_SPAN) * x0, 3e5) / scale
    weight = [1.0 / np.sqrt([noise.variance(c) for c in t.channels]) for t in targets]
    cache: dict[tuple[float, ...], list[Features]] = {}

    def features(z: np.ndarray) -> list[Features]:
        key = tuple(z)
        if key not in cache:
            moved = params.with_values(dict(zip(names, z * scale)), origin="calibrated")
            rival = Rival("calibrating", moved, {n: 1e-3 * s for n, s in zip(names, scale)})
            cache[key] = [predict_features(rival, run, channels) for run in runs]
        return cache[key]

    def residual(z: np.ndarray) -> np.ndarray:
        return np.concatenate([(f.values - t.values) * w for f, t, w in zip(features(z), targets, weight)])

    def jacobian(z: np.ndarray) -> np.ndarray:
        return np.vstack([f.jacobian * scale * w[:, None] for f, w in zip(features(z), weight)])

    fit = least_squares(residual, x0 / scale, jac=jacobian, bounds=(lower, upper))
    return params.with_values(dict(zip(names, fit.x * scale)), origin="calibrated on the archive")
