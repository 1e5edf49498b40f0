"""A rival's prediction of a candidate run, as the features the criterion compares, with
their exact slopes in the rival's uncertain values.

The rig records a run's settled window (docs/campaign.md); the model predicts it from
rest over settle + record (candidates.py). What is compared is each compared channel's
cycle-averaged waveform over the record window: ``PHASE_BINS`` phase bins of the
excitation's cycle (an offline run, at an imposed speed, has one bin: the mean). Averaging
over whole cycles leaves what a model predicts of a periodic run and little of the
integrator's step pattern.

The slopes come from one integration with the forward sensitivities (model/sensitivity.py,
model/rosenbrock.py, as the diagnosis's fits take them: Eqs 1-29 with their slopes in the
model's constants), started at rest: the rest state's own slope (it depends on the tank
pressure P_r) is a difference of the start. A parameter without analytic slopes
(sensitivity.NotDifferentiable) is left out of the propagation and named in
``Features.unpropagated``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from model import sensitivity
from model.comparison.prediction import RTOL
from model.design.candidates import CandidateRun, experiment
from model.parameters import ParameterSet
from model.solver import simulator_for

PHASE_BINS = 20
"""Phase bins of one excitation cycle (the diagnosis's cycle residual uses ten; twenty keep
a stroke's shape, the valves opening, in a few bins)."""
RATE_HZ = 1000.0
"""The diagnosis's comparison grid (model/comparison/grid.py)."""
TANK = "p_tank_pa"
"""The tank (return) pressure P_r as a sensor would read it: a constant of the model."""


@dataclass(frozen=True)
class Rival:
    """One explanation left: the diagnosis's cause (a mechanism id, or ``nominal``) with
    the values it was calibrated to on the archive, and what the archive left uncertain."""

    cause: str
    params: ParameterSet
    std: Mapping[str, float] = field(default_factory=dict)
    """Parameter name -> standard deviation (SI) the archive left it (its 95 % interval / 3.92)."""


@dataclass(frozen=True)
class Features:
    """One rival's prediction of one candidate run."""

    channels: tuple[str, ...]
    """The channel of each feature (PHASE_BINS features per channel, one offline)."""
    values: np.ndarray
    """(m,) the cycle-averaged waveform, SI."""
    jacobian: np.ndarray
    """(m, P) d(values)/d(parameters), SI."""
    parameters: tuple[str, ...]
    std: np.ndarray
    """(P,) each parameter's standard deviation."""
    means: dict[str, float]
    """Each channel's mean over the record window: the outcome an engineer reads."""
    unpropagated: tuple[str, ...] = ()

    def covariance(self) -> np.ndarray:
        """J C J^T: the prediction's spread from the rival's own parameter uncertainty."""
        js = self.jacobian * self.std
        return js @ js.T

    def of(self, channels: Sequence[str]) -> np.ndarray:
        """The mask of these channels' features."""
        return np.isin(np.array(self.channels), list(channels))


def predict_features(rival: Rival, run: CandidateRun, channels: Sequence[str]) -> Features:
    """The rival's cycle-averaged prediction of the run on channels, with its slopes."""
    exp = experiment(run)
    n = int(round(exp.duration_s * RATE_HZ)) + 1
    t = np.arange(n) / RATE_HZ
    x, v, a = exp.excitation.sample(t)
    params = rival.params
    sim = simulator_for(params, exp, RATE_HZ, RTOL, (float(x[0]), float(v[0]), float(a[0])))
    names, unpropagated = _differentiable(params, rival, exp.accumulator_l, exp.load_ohm)
    model_channels = [c for c in channels if c != TANK]
    if names:
        moves = sensitivity.perturbed(params, names, _scales(params, rival, names), exp.accumulator_l, exp.load_ohm)
        start = (float(x[0]), float(v[0]), float(a[0]))
        s0 = sensitivity.start_slopes(params, moves, sim.y, lambda moved: simulator_for(moved, exp, RATE_HZ, RTOL,
                                                                                       start).y)
        states, slopes = sim.run_with_sensitivities(x, v, a, sensitivity.constant_slopes(moves), s0)
        series, slope = sensitivity.channel_sensitivities(states, slopes, x, v, sim.constants, moves, model_channels)
    else:
        series, slope = sim.run_from_present(x, v, a).channels, {}
    if TANK in channels:
        series = {**series, TANK: np.full(n, params["return_gauge_pa"])}
        slope = {p: {**s, TANK: np.full(n, 1.0 if p == "return_gauge_pa" else 0.0)} for p, s in slope.items()}
    return _binned(run, t, series, slope, channels, tuple(names), rival, unpropagated)


def _differentiable(params: ParameterSet, rival: Rival, accumulator_l: float,
                    load_ohm: float | None) -> tuple[list[str], tuple[str, ...]]:
    """The rival's uncertain values the sensitivities can carry, and those they cannot."""
    names = [n for n, s in rival.std.items() if s > 0 and n in params]
    ok = [n for n, scale in zip(names, _scales(params, rival, names))
          if sensitivity.has_slopes(params, n, scale, accumulator_l, load_ohm)]
    return ok, tuple(n for n in names if n not in ok)


def _scales(params: ParameterSet, rival: Rival, names: Sequence[str]) -> list[float]:
    return [max(abs(params[n]), rival.std[n]) for n in names]


def _binned(run: CandidateRun, t: np.ndarray, series: Mapping[str, np.ndarray],
            slope: Mapping[str, Mapping[str, np.ndarray]], channels: Sequence[str], names: tuple[str, ...],
            rival: Rival, unpropagated: tuple[str, ...]) -> Features:
    """Each channel's record window averaged into its phase bins, the slopes alike."""
    window = t >= run.settle_s - 1e-9
    bins = _phase_bins(run, t[window])
    counts = np.bincount(bins, minlength=bins.max() + 1).astype(float)

    def average(values: np.ndarray) -> np.ndarray:
        return np.bincount(bins, weights=values[window], minlength=counts.size) / np.maximum(counts, 1.0)

    values, jac, owner = [], [], []
    for c in channels:
        values.append(average(series[c]))
        jac.append(np.column_stack([average(slope[p][c]) for p in names]) if names else np.zeros((counts.size, 0)))
        owner += [c] * counts.size
    return Features(channels=tuple(owner), values=np.concatenate(values), jacobian=np.vstack(jac),
                    parameters=names, std=np.array([rival.std[p] for p in names]),
                    means={c: float(np.mean(series[c][window])) for c in channels}, unpropagated=unpropagated)


def _phase_bins(run: CandidateRun, t: np.ndarray) -> np.ndarray:
    """Each sample's phase bin of the excitation's cycle (0 throughout an offline run)."""
    if run.period_s is None:
        return np.zeros(t.size, dtype=np.int64)
    phase = (t % run.period_s) / run.period_s
    return np.minimum((phase * PHASE_BINS).astype(np.int64), PHASE_BINS - 1)
