"""Fitting a model extension to the training runs.

An extension's parameters (model/mechanisms.py), together with the nominal parameters it
could alias (``FitTask.calibrated``: re-calibrated, not taken as given), are fitted by scipy.optimize.least_squares
(trust-region reflective, within the mechanism's bounds) on the training runs; every evaluation simulates each training run driven by its measured
displacement (model/comparison/prediction.py) and compares every recorded channel. The
residual of channel c in run r is weighted by 1 / (sqrt(N) range), so the cost is the
sum over runs and channels of NRMSE^2: every channel counts alike, whatever its unit.

The optimiser works on value / scale (each parameter's typical magnitude), and sees the
residuals and their Jacobian in the orthonormal basis of [f J], n + 1 numbers in place of
the 500k rows (model/diagnosis/reduced.py: the same path in exact arithmetic). The Jacobian
(``_Objective.jacobian``) is exact: each training run is integrated once with the forward
sensitivities of every model parameter (model/sensitivity.py, ``Jacobian.SENSITIVITIES``),
for about the cost of three or four simulations whatever the number of parameters, where
finite differences cost one simulation per parameter; a sensor skew's column is the
prediction's slope in time, a difference of the interpolation with no simulation in it. A
parameter without analytic slopes (sensitivity.NotDifferentiable), and every parameter
under ``Jacobian.DIFFERENCES`` (kept to measure against: bench/diagnose.py), takes forward
differences of whole simulations, stepped by 5 % of the larger of its scale and value (large
enough that the adaptive integrator's step-size pattern does not show in the column:
scipy's own ``diff_step`` is relative to the value, which gave a parameter near 0 a step
inside the integrator's error).
The 95 % intervals come from the Gauss-Newton covariance s^2 (J^T J)^-1, inflated by the
residuals' autocorrelation (N / N_eff with N_eff = N (1 - rho) / (1 + rho), rho the
lag-one autocorrelation): a residual dominated by slowly varying model error holds fewer
independent samples than it has samples.

Values identification determined with an interval (``FitTask.priors``: mean and standard
deviation) add one penalty row each, (value - mean) / std, after the trajectory's rows, and
their constant rows to the Jacobian: a trajectory fit moves such a value only as far as its
own data outweigh identification's (model/diagnosis/priors.py). ``FitOutcome.gradient`` is
the trajectory cost's slope in each fitted value at the end, 2 J^T r of the trajectory rows
alone (what the data want, model/diagnosis/bounds.py), and ``FitOutcome.bounds`` the bounds
each value was fitted within.

Values the task carries in ``start`` that it does not free (the reference model's
re-calibrated nominal values) are held where the reference put them, so a candidate has
every freedom its reference had and those of its own mechanism on top.

``fit`` is a plain function of picklable values, so executors (model/executor.py) can run
candidate fits in other processes or on a Dask cluster.
"""

from __future__ import annotations

import enum
import math
import os
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from model.comparison.grid import PreparedRun, at_samples
from model.comparison.prediction import predict, predict_with_sensitivities
from model.diagnosis.reduced import Reduced, linear_floor
from model.identification.statistics import lag_one_independent_fraction
from model.mechanisms import (
    MECHANISM_BY_ID,
    Extension,
    MechanismParameter,
    calibration_parameters,
    skew_name,
)
from model.parameters import ParameterSet
from model.sensitivity import has_slopes

DIFF_STEP = 0.05
TOLERANCE = 1e-4
"""Relative change of cost and parameters at which a fit stops: a parameter known to
0.01 % is far better known than its confidence interval."""
MAX_EVALUATIONS = 40
SCREEN_EVALUATIONS = 3
"""Evaluations each start of a multi-start fit gets before the best is carried on: the
start and two steps, enough for the calibrated values to move along with the start (the
valley it is in shows), a third of a converged fit's."""
FAILED_RESIDUAL = 10.0
"""Weighted residual put where a simulation gives no finite value (NRMSE 10)."""
Z95 = 1.959964
T = TypeVar("T")
RUN_THREADS = os.cpu_count() or 1
"""Threads a fit spreads its training runs over (``_each_run``)."""
SKEW_STEP_S = 1e-5
"""A sensor skew's difference step (s): a hundredth of the 1 kHz grid's interval, on the
linear interpolation between grid samples."""


class Jacobian(enum.Enum):
    """How a fit takes the Jacobian of its residuals."""

    SENSITIVITIES = "sensitivities"
    """Forward sensitivities, one integration per run (model/sensitivity.py)."""
    DIFFERENCES = "differences"
    """Forward differences, one simulation per run and parameter (the method before them)."""


@dataclass(frozen=True)
class FitTask:
    """Fit ``mechanisms`` and the ``calibrated`` nominal parameters on ``train`` (starting
    from ``start``, whose other values stay fixed), then predict ``predict_runs``."""

    mechanisms: tuple[str, ...]
    nominal: ParameterSet
    train: tuple[PreparedRun, ...]
    predict_runs: tuple[PreparedRun, ...]
    start: Extension = field(default_factory=Extension)
    calibrated: tuple[str, ...] = ()
    jacobian: Jacobian = Jacobian.SENSITIVITIES
    priors: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """name -> (mean, standard deviation) in SI: a penalty row for each one the fit frees."""


@dataclass(frozen=True)
class FitOutcome:
    extension: Extension
    ci95: dict[str, tuple[float, float]]
    training_cost: float
    """Sum over training runs and channels of NRMSE^2, and of the prior rows' squares."""
    evaluations: int
    message: str
    predictions: dict[str, dict[str, np.ndarray]] = field(repr=False)
    """run_id -> channel -> prediction at the compared samples (skews applied)."""
    gradient: dict[str, float] = field(default_factory=dict)
    """d(trajectory cost)/d(value) per fitted value at the end, SI (the prior rows left out)."""
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    """name -> (lower, upper) each fitted value was fitted within, SI."""


def fit(task: FitTask) -> FitOutcome:
    """Fit the task's extension and predict every requested run with it."""
    free = [*calibration_parameters(task.nominal, task.calibrated), *fitted_parameters(task.mechanisms, task.train)]
    fixed = {k: v for k, v in task.start.values.items() if k not in {p.name for p in free}}
    model = _Objective(task.nominal, task.train, task.mechanisms, free, fixed, task.jacobian)
    priors = _Priors(free, task.priors)
    gradient: dict[str, float] = {}
    if free:
        res = _multi_start_fit(model, free, task.start.values, priors)
        extension = model.extension(res.x)
        ci95 = _intervals(res.x, res.jac, res.fun, free, model.block_sizes)
        cost, evaluations, message = float(np.sum(res.fun ** 2)), int(res.nfev), str(res.message)
        gradient = _trajectory_gradient(res, free, sum(model.block_sizes))
    else:
        extension = Extension(task.mechanisms, fixed)
        cost = float(np.sum(model.residuals(np.zeros(0)) ** 2))
        ci95, evaluations, message = {}, 1, "nothing to fit"
    params = task.nominal.with_values(extension.model_overrides(), origin="diagnosis")
    predictions = {run.run_id: at_samples(run, predict(params, run), extension.skews_s())
                   for run in task.predict_runs}
    return FitOutcome(extension, ci95, cost, evaluations, message, predictions, gradient,
                      {p.name: (p.lower, p.upper) for p in free})


def _trajectory_gradient(res: OptimizeResult, free: list[MechanismParameter], rows: int) -> dict[str, float]:
    """2 J^T r over the trajectory's rows, per unit of each value (SI)."""
    slope = 2.0 * res.jac[:rows].T @ res.fun[:rows]
    return {p.name: float(g / p.scale) for p, g in zip(free, slope)}


class _Priors:
    """The penalty rows (value - mean) / std of the free values with a prior, and their
    constant Jacobian (d row / d u = scale / std)."""

    def __init__(self, free: list[MechanismParameter], priors: Mapping[str, tuple[float, float]]):
        self.index = [i for i, p in enumerate(free) if p.name in priors]
        self.mean = np.array([priors[free[i].name][0] for i in self.index])
        self.std = np.array([priors[free[i].name][1] for i in self.index])
        self.scale = np.array([free[i].scale for i in self.index])
        self.size = len(free)
        self.count = len(self.index)

    def rows(self, u: np.ndarray) -> np.ndarray:
        return (u[self.index] * self.scale - self.mean) / self.std

    def jacobian(self) -> np.ndarray:
        out = np.zeros((len(self.index), self.size))
        out[np.arange(len(self.index)), self.index] = self.scale / self.std
        return out


def fitted_parameters(mechanisms: tuple[str, ...], runs: tuple[PreparedRun, ...]) -> list[MechanismParameter]:
    """The parameters a fit varies: every parameter of its mechanisms, a skew only for a
    channel the runs recorded."""
    recorded = {c for run in runs for c in run.channels}
    free = []
    for mid in mechanisms:
        for p in MECHANISM_BY_ID[mid].parameters:
            if not p.name.startswith("skew_") or any(p.name == skew_name(c) for c in recorded):
                free.append(p)
    return free


def _multi_start_fit(model: _Objective, free: list[MechanismParameter], given: Mapping[str, float],
                     priors: _Priors) -> OptimizeResult:
    """The least-squares fit from the given values (else the initial ones), and from each of
    the other ``starts`` of a parameter not given (one parameter moved at a time, with the
    calibrated values it ``carries``); the best is carried on to convergence. The given
    values are screened for ``SCREEN_EVALUATIONS``. Another start is judged by where its
    slopes lead, not only by its cost: a cause a calibrated value has absorbed (a rectifier
    drop in k_V and R_in) costs more at its true value until the calibrated values move back
    with it. One evaluation with the slopes gives the floor of its linearised valley
    (``reduced.linear_floor``); only a start whose floor lies below the given values' screened
    cost is screened like them, so a valley that cannot win costs one evaluation, not
    three (in the bench's round 1 no such start won, at 3x-5000x the cost)."""
    lower = np.array([p.lower / p.scale for p in free])
    upper = np.array([p.upper / p.scale for p in free])

    def residuals(u: np.ndarray) -> np.ndarray:
        return np.concatenate([model.residuals(u), priors.rows(u)])

    def transposed_jacobian(u: np.ndarray, out: np.ndarray) -> None:
        model.jacobian(u, upper, out[:, :model.rows])
        out[:, model.rows:] = priors.jacobian().T

    def problem() -> Reduced:
        """A least_squares run's view of the residuals (model/diagnosis/reduced.py): its
        first point is accepted whatever it costs."""
        model.start_run()
        return Reduced(residuals, transposed_jacobian, len(free))

    def run(u0: np.ndarray, evaluations: int) -> OptimizeResult:
        reduced = problem()
        return least_squares(reduced.residuals, u0, jac=reduced.jacobian, bounds=(lower, upper),
                             ftol=TOLERANCE, xtol=TOLERANCE, max_nfev=evaluations, method="trf")

    base = np.array([_inside(given.get(p.name, p.initial), p) / p.scale for p in free])
    index = {p.name: i for i, p in enumerate(free)}
    starts = [base]
    for i, p in enumerate(free):
        for value in (() if p.name in given else p.starts):
            u = base.copy()
            u[i] = _inside(value, p) / p.scale
            for name in p.carries:  # moved along the valley where they trade places
                if name in index:
                    j = index[name]
                    u[j] = _inside(base[j] * free[j].scale + value - base[i] * p.scale, free[j]) / free[j].scale
            starts.append(u)
    final = run(base, MAX_EVALUATIONS) if len(starts) == 1 else _screened(run, problem, starts, lower, upper)
    final.fun, final.jac = problem().full(final.x)
    return final


def _screened(run: Callable[[np.ndarray, int], OptimizeResult], problem: Callable[[], Reduced],
              starts: list[np.ndarray], lower: np.ndarray, upper: np.ndarray) -> OptimizeResult:
    """The first start screened for ``SCREEN_EVALUATIONS``, each other one by its linear
    floor first (and screened too if that lies below the first's screened cost), the best
    carried on to convergence."""
    screened = [run(starts[0], SCREEN_EVALUATIONS)]
    for u in starts[1:]:
        reduced = problem()
        if 0.5 * linear_floor(reduced.residuals(u), reduced.jacobian(u), u, lower, upper) < screened[0].cost:
            screened.append(run(u, SCREEN_EVALUATIONS))  # its first point is the one just evaluated
    best = min(screened, key=lambda r: r.cost)
    if best.status != 0:  # converged within the screening budget
        return best
    final = run(best.x, MAX_EVALUATIONS)
    final.nfev += sum(r.nfev for r in screened) + len(starts) - len(screened)
    return final


def _inside(value: float, p: MechanismParameter) -> float:
    margin = 1e-6 * (p.upper - p.lower)
    return min(max(value, p.lower + margin), p.upper - margin)


class _Objective:
    """Weighted residuals of the training runs for an extension's parameter vector, and
    their Jacobian.

    Where the fit has parameters with sensitivities, an evaluation integrates with them
    (``_evaluated``) unless the one before it was rejected: least_squares asks for the
    Jacobian at each point it accepts (one that costs less than the best so far), right
    after the residuals there, and the integration that gave the residuals has then given
    the Jacobian's columns too (the states are bit for bit those of a plain run). A
    rejected point has cost the sensitivities for nothing; after a rejection the trust
    region shrinks and the next point is likelier to be rejected too, so it is simulated
    plainly and integrated again with the sensitivities only if accepted. Two evaluations
    are kept: the last, and the lowest-cost one (a multi-start fit carries its best start
    on from there).
    """

    def __init__(self, nominal: ParameterSet, runs: tuple[PreparedRun, ...], mechanisms: tuple[str, ...],
                 free: list[MechanismParameter], fixed: dict[str, float], jacobian: Jacobian = Jacobian.SENSITIVITIES):
        self.nominal, self.runs, self.mechanisms, self.free, self.fixed = nominal, runs, mechanisms, free, fixed
        self._last: _Evaluation | None = None
        self._lowest: _Evaluation | None = None
        self._rejected, self._best_in_run = False, math.inf
        self.block_sizes = [run.index.size for run in runs for _ in run.channels]
        model_parameters = [i for i, p in enumerate(free) if not p.name.startswith("skew_")]
        self._exact = _with_sensitivities(nominal, [free[i] for i in model_parameters], runs) \
            if jacobian is Jacobian.SENSITIVITIES else {}
        self._differenced = [i for i in model_parameters if free[i].name not in self._exact]

    @property
    def rows(self) -> int:
        return sum(self.block_sizes)

    def start_run(self) -> None:
        """A new least_squares run begins: its first point is accepted whatever it costs."""
        self._rejected, self._best_in_run = False, math.inf

    def extension(self, u: np.ndarray) -> Extension:
        return Extension(self.mechanisms, {**self.fixed, **{p.name: float(x * p.scale) for p, x in zip(self.free, u)}})

    def jacobian(self, u: np.ndarray, upper: np.ndarray, out: np.ndarray) -> None:
        """The residuals' Jacobian in u, transposed into out (parameters, rows): the model
        parameters' columns from the forward sensitivities, the skews' from the prediction's
        slope in time, the rest by differences (``_differenced``)."""
        ext = self.extension(u)
        skews = ext.skews_s()
        kept = self._evaluated(ext.model_overrides(), with_slopes=bool(self._exact))
        grids, slopes = kept.grids, kept.slopes or {}
        for i, p in enumerate(self.free):
            if p.name in self._exact:
                self._weighted(skews, slopes[p.name], out[i])
                out[i] *= -p.scale
            elif p.name.startswith("skew_"):
                self._skew_column(grids, skews, p.name, out[i])
                out[i] *= p.scale
        f0 = self._residuals(grids, skews)
        for i in self._differenced:
            out[i] = self._difference_column(u, i, upper, f0)
        out[:, np.abs(f0) >= FAILED_RESIDUAL] = 0.0  # a failed simulation's samples: no slope
        out[:, ~np.all(np.isfinite(out), axis=0)] = 0.0

    def _difference_column(self, u: np.ndarray, i: int, upper: np.ndarray, f0: np.ndarray) -> np.ndarray:
        """A forward difference, the parameter stepped by ``DIFF_STEP`` times the larger of
        its scale and its value (back from its upper bound). scipy's ``diff_step`` is
        relative to the value alone: a parameter at or near 0 (a refill preload the
        reference put at its bound, a torque started at 0) got a step of a few pascal or
        less, inside the integrator's error, and a Jacobian column of noise."""
        step = DIFF_STEP * max(1.0, abs(float(u[i])))
        if u[i] + step > upper[i]:
            step = -step
        moved = np.array(u, dtype=float)
        moved[i] += step
        ext = self.extension(moved)
        return (self._residuals(self._simulated(ext.model_overrides()), ext.skews_s()) - f0) / step

    def _skew_column(self, grids: list[dict[str, np.ndarray]], skews: dict[str, float], name: str,
                     out: np.ndarray) -> None:
        """d(residual)/d(skew) (s^-1) of the one channel the skew delays, by a central
        difference of the interpolation (``SKEW_STEP_S``); zero elsewhere."""
        up = {c: t + SKEW_STEP_S if skew_name(c) == name else t for c, t in skews.items()}
        down = {c: t - SKEW_STEP_S if skew_name(c) == name else t for c, t in skews.items()}
        later = np.empty_like(out)
        self._weighted(up, grids, later)
        self._weighted(down, grids, out)
        out -= later
        out /= 2.0 * SKEW_STEP_S

    def _weighted(self, skews: Mapping[str, float], values: list[dict[str, np.ndarray]], out: np.ndarray) -> None:
        """Grid values (one dict per run) at the compared samples, delayed by the skews and
        weighted as the residuals are, into out in the residuals' order."""
        start = 0
        for run, grid in zip(self.runs, values):
            at = at_samples(run, grid, skews)
            for c in run.channels:
                end = start + run.index.size
                np.multiply(at[c], math.sqrt(run.weight(c)), out=out[start:end])
                start = end

    def residuals(self, u: np.ndarray) -> np.ndarray:
        ext = self.extension(u)
        kept = self._evaluated(ext.model_overrides(), with_slopes=bool(self._exact) and not self._rejected)
        f = self._residuals(kept.grids, ext.skews_s())
        cost = float(f @ f)
        self._rejected = cost >= self._best_in_run  # least_squares keeps a point only if it costs less
        self._best_in_run = min(self._best_in_run, cost)
        if self._lowest is None or cost < self._lowest.cost:
            self._lowest = replace(kept, cost=cost)
        return f

    def _residuals(self, grids: list[dict[str, np.ndarray]], skews: Mapping[str, float]) -> np.ndarray:
        blocks = []
        for run, grid in zip(self.runs, grids):
            pred = at_samples(run, grid, skews)
            for c in run.channels:
                blocks.append((run.measured[c] - pred[c]) * math.sqrt(run.weight(c)))
        return np.nan_to_num(np.concatenate(blocks), nan=FAILED_RESIDUAL, posinf=FAILED_RESIDUAL,
                             neginf=-FAILED_RESIDUAL)

    def _evaluated(self, overrides: dict[str, float], with_slopes: bool) -> _Evaluation:
        """Every run's compared channels and, with_slopes, per parameter with sensitivities
        every run's {channel: slope}: an evaluation kept if one has them, else one
        integration per run, kept as the last."""
        key = tuple(sorted(overrides.items()))
        for kept in (self._last, self._lowest):
            if kept is not None and kept.key == key and (kept.slopes is not None or not with_slopes):
                return kept
        if with_slopes:
            self._last = _Evaluation(key, *self._with_slopes(overrides))
        else:
            self._last = _Evaluation(key, self._simulated(overrides), None)
        if self._lowest is not None and self._lowest.key == key:  # now with its slopes
            self._lowest = replace(self._last, cost=self._lowest.cost)
        return self._last

    def _simulated(self, overrides: dict[str, float]) -> list[dict[str, np.ndarray]]:
        params = self.nominal.with_values(overrides, origin="diagnosis")
        return _each_run(lambda run: _compared(predict(params, run), run), self.runs)

    def _with_slopes(self, overrides: dict[str, float],
                     ) -> tuple[list[dict[str, np.ndarray]], dict[str, list[dict[str, np.ndarray]]]]:
        params = self.nominal.with_values(overrides, origin="diagnosis")
        names = list(self._exact)
        scales = [self._exact[n] for n in names]
        both = _each_run(lambda run: predict_with_sensitivities(params, run, names, scales), self.runs)
        return [grid for grid, _ in both], {n: [slopes[n] for _, slopes in both] for n in names}


@dataclass(frozen=True)
class _Evaluation:
    """One point's simulations: every run's compared channels, and their slopes in the
    parameters with sensitivities (None: simulated plainly)."""

    key: tuple
    grids: list[dict[str, np.ndarray]]
    slopes: dict[str, list[dict[str, np.ndarray]]] | None
    cost: float = math.inf


def _each_run(fn: Callable[[PreparedRun], T], runs: tuple[PreparedRun, ...]) -> list[T]:
    """fn of every run, the runs spread over a thread per core: the integrations run
    without the interpreter's lock (model/compiled.py), so a fit alone in its process (the
    reference's, a polish, a recalibration) uses every core, not one. Each run's result
    depends on that run alone: the same whatever the threads."""
    with ThreadPoolExecutor(max_workers=RUN_THREADS) as pool:
        return list(pool.map(fn, runs))


def _with_sensitivities(nominal: ParameterSet, free: list[MechanismParameter],
                        runs: tuple[PreparedRun, ...]) -> dict[str, float]:
    """{name: scale} of the free model parameters with analytic slopes in every run's
    conditions (the others are differenced)."""
    return {p.name: p.scale for p in free
            if all(has_slopes(nominal, p.name, p.scale, run.accumulator_l, run.load_ohm) for run in runs)}


def _compared(grid: dict[str, np.ndarray], run: PreparedRun) -> dict[str, np.ndarray]:
    return {c: grid[c] for c in run.channels}


def _intervals(u: np.ndarray, jac: np.ndarray, fun: np.ndarray, free: list[MechanismParameter],
               block_sizes: list[int]) -> dict[str, tuple[float, float]]:
    """95 % intervals from the Gauss-Newton covariance, inflated for autocorrelation."""
    n, k = fun.size, u.size
    s2 = float(fun @ fun) / max(n - k, 1)
    inflation = 1.0 / lag_one_independent_fraction(fun, block_sizes, demean=True, max_rho=0.999)
    cov = s2 * inflation * np.linalg.pinv(jac.T @ jac)
    half = Z95 * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return {p.name: (float((x - h) * p.scale), float((x + h) * p.scale)) for p, x, h in zip(free, u, half)}
