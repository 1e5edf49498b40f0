"""Which few terms explain a balance's residual: stepwise sparse regression.

The residual of a balance (model/diagnosis/balances.py) is regressed on its candidate
terms by forward-backward stepwise least squares, a sparse regression that copes with
nearly collinear terms (omega, Q_m and I move together in a run) better than thresholding
one full fit:

1. terms that repeat another (cosine similarity above ``ALIAS_COSINE``, e.g. sign(omega)
   and a constant when the shaft never stops) are merged into the first, as its aliases;
2. forward: add the term that lowers the residual sum of squares most, while its partial
   F statistic exceeds ``F_MIN`` and its contribution (RMS of coefficient times term) is
   at least ``MIN_CONTRIBUTION`` of the balance's flux (motor torque, EMF or motor flow):
   0.2 % for the rotor and the circuit, whose residuals close to 0.1 % on a rig without
   effects, 1 % for the motor node, whose flows are pressure derivatives times
   compliances and close to about 2 % on a simulated rig;
3. backward: drop any selected term that no longer passes both tests, the weakest first.

A calibration term with a nominal coefficient (``BalanceData.calibration_scale``: one the
rotor balance is built from, such as k_T I) enters only as a correction of that
coefficient, at most ``MAX_CALIBRATION_CORRECTION`` of it (bounded least squares, in the
full model too): its
coefficient near minus its nominal value would not correct the parameter but remove it,
and a set of such terms rebuilds the residual they were computed from, noise and any
missing term included (balances.py keeps the rotor's torque scale out of the terms for
the same reason). With the bounds, a missing term such as omega |omega| must explain the
residual on its own merits.

The F statistic measures a term's drop in the sum of squares against the noise, taken
from the full model (every term at once, calibration terms within their bounds: whatever
structure the terms can absorb is absorbed there, so its residual is the noise), and counts independent samples, not
samples: N_eff = N (1 - rho) / (1 + rho) with rho the full residual's lag-one
autocorrelation within each run, at most ``MAX_NOISE_RHO`` (what the band filter leaves of
white noise at twice its cut-off; a residual more correlated than that is left-over
structure the terms cannot take, and counting it as noise would hide every term). Measured against a sparse model's own residual instead,
a missing term would pass for correlated noise and hide every other one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from model.diagnosis.balances import TERMS, BalanceData
from model.identification.statistics import lag_one_independent_fraction

ALIAS_COSINE = 0.9995
F_MIN = 25.0
"""A t statistic of 5: far beyond what noise gives among a dozen terms."""
MIN_CONTRIBUTION = {"rotor": 0.002, "generator_circuit": 0.002, "motor_node": 0.01}
MAX_NOISE_RHO = 0.5
MAX_CALIBRATION_CORRECTION = 0.5
"""A calibration term's coefficient is at most this fraction of its nominal value
(``BalanceData.calibration_scale``): a correction of the parameter, not its removal."""
Z95 = 1.959964


@dataclass(frozen=True)
class SelectedTerm:
    name: str
    coefficient: float
    ci95: tuple[float, float]
    contribution: float
    """RMS of coefficient x term, as a fraction of the balance's flux."""
    aliases: tuple[str, ...]


@dataclass(frozen=True)
class SparseFit:
    balance: str
    selected: tuple[SelectedTerm, ...]
    residual_rms: float
    """RMS of the balance residual before the terms, in the balance's unit."""
    flux_rms: float
    explained: float
    """Fraction of the residual's sum of squares the selected terms explain."""


def sparse_fit(balance: str, data: Sequence[BalanceData]) -> SparseFit:
    """The sparse model of one balance's residual over some runs."""
    problem = _stack(balance, data)
    y, columns = problem.y, problem.columns
    flux = float(np.mean([d.flux_rms for d in data]))
    kept, aliases = _merge_aliases(columns)
    noise = _Noise.of_full_model(problem, kept, MIN_CONTRIBUTION[balance] * flux)
    active: list[str] = []
    while (added := _best_addition(problem, kept, active, noise)) is not None:
        active.append(added)
        while (weakest := _weakest(problem, active, noise)) is not None:
            active.remove(weakest)
        if added not in active:
            break
    coef = problem.coefficients(active)
    cov = noise.per_sample * np.linalg.pinv(_design(columns, active).T @ _design(columns, active)) if active else None
    fitted = _design(columns, active) @ coef if active else np.zeros_like(y)
    selected = tuple(
        SelectedTerm(name, float(b), (float(b - Z95 * math.sqrt(v)), float(b + Z95 * math.sqrt(v))),
                     _contribution(b, columns[name], flux), tuple(aliases.get(name, ())))
        for name, b, v in zip(active, coef, np.diag(cov) if cov is not None else [])
    )
    total = float(y @ y)
    explained = 1.0 - float((y - fitted) @ (y - fitted)) / total if total > 0 else 0.0
    return SparseFit(balance, selected, float(np.sqrt(np.mean(y * y))) if y.size else 0.0, flux, explained)


def term_prediction(fit: SparseFit, data: Sequence[BalanceData]) -> tuple[np.ndarray, np.ndarray]:
    """Residual and the fit's terms on other runs (held-out validation)."""
    y = np.concatenate([d.residual for d in data])
    pred = np.zeros_like(y)
    for t in fit.selected:
        pred += t.coefficient * np.concatenate([d.terms[t.name] for d in data])
    return y, pred


def _stack(balance: str, data: Sequence[BalanceData]) -> _Problem:
    y = np.concatenate([d.residual for d in data])
    columns = {}
    for term in TERMS[balance]:
        col = np.concatenate([d.terms[term.name] for d in data])
        if np.any(col != 0):
            columns[term.name] = col
    bounds = {term.name: MAX_CALIBRATION_CORRECTION * float(np.mean([d.calibration_scale[term.name] for d in data]))
              for term in TERMS[balance]
              if term.calibrates and term.name in columns and all(term.name in d.calibration_scale for d in data)}
    return _Problem(y, columns, bounds, [d.residual.size for d in data])


@dataclass(frozen=True)
class _Problem:
    """A balance's stacked residual, its candidate terms, and the bound on each calibration
    term's coefficient."""

    y: np.ndarray
    columns: dict[str, np.ndarray]
    bounds: dict[str, float]
    blocks: list[int]
    """Samples of each run, in order."""

    def coefficients(self, names: Sequence[str]) -> np.ndarray:
        """Least squares, each calibration term's coefficient within its bound."""
        if not names:
            return np.zeros(0)
        a = _design(self.columns, names)
        if not any(n in self.bounds for n in names):
            return np.linalg.lstsq(a, self.y, rcond=None)[0]
        scale = np.sqrt(np.mean(a * a, axis=0))
        scale[scale == 0] = 1.0
        limit = np.array([self.bounds.get(n, np.inf) for n in names]) * scale
        return lsq_linear(a / scale, self.y, bounds=(-limit, limit), method="bvls").x / scale

    def sse(self, names: Sequence[str]) -> float:
        e = self.y - _design(self.columns, names) @ self.coefficients(names) if names else self.y
        return float(e @ e)


def _merge_aliases(columns: dict[str, np.ndarray]) -> tuple[list[str], dict[str, list[str]]]:
    kept: list[str] = []
    aliases: dict[str, list[str]] = {}
    for name, col in columns.items():
        twin = next((k for k in kept if _cosine(col, columns[k]) > ALIAS_COSINE), None)
        if twin is None:
            kept.append(name)
        else:
            aliases.setdefault(twin, []).append(name)
    return kept, aliases


def _cosine(a: np.ndarray, b: np.ndarray) -> float:
    return abs(float(a @ b)) / math.sqrt(float(a @ a) * float(b @ b))


def _design(columns: dict[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    return np.column_stack([columns[n] for n in names])


@dataclass(frozen=True)
class _Noise:
    """The noise a term's drop in the sum of squares is measured against."""

    per_sample: float
    """SSE_full / (N_eff - terms): the variance per sample, inflated by N / N_eff for the
    autocorrelation (the drop a noise-only term causes is this times a chi-square(1))."""
    min_contribution: float
    """Smallest RMS of coefficient x term worth a term, in the balance's unit."""

    @classmethod
    def of_full_model(cls, problem: _Problem, kept: list[str], min_contribution: float) -> _Noise:
        e = problem.y - _design(problem.columns, kept) @ problem.coefficients(kept) if kept else problem.y
        return cls(float(e @ e) / max(e.size * lag_one_independent_fraction(e, problem.blocks, demean=False, max_rho=MAX_NOISE_RHO) - len(kept), 1.0), min_contribution)

    def f_statistic(self, drop: float) -> float:
        return drop / self.per_sample if self.per_sample > 0 else math.inf


def _passes(problem: _Problem, with_term: list[str], term: str, noise: _Noise) -> float | None:
    """The term's partial F statistic in the model with_term, or None if it fails a test."""
    without = [n for n in with_term if n != term]
    f = noise.f_statistic(problem.sse(without) - problem.sse(with_term))
    b = problem.coefficients(with_term)[with_term.index(term)]
    if f < F_MIN or _contribution(b, problem.columns[term], 1.0) < noise.min_contribution:
        return None
    return f


def _best_addition(problem: _Problem, kept: list[str], active: list[str], noise: _Noise) -> str | None:
    candidates = [n for n in kept if n not in active]
    if not candidates:
        return None
    best = min(candidates, key=lambda n: problem.sse([*active, n]))
    return best if _passes(problem, [*active, best], best, noise) is not None else None


def _weakest(problem: _Problem, active: list[str], noise: _Noise) -> str | None:
    """The selected term that fails its tests with the lowest F, if any does."""
    failing = [(noise.f_statistic(problem.sse([n for n in active if n != name]) - problem.sse(active)), name)
               for name in active if _passes(problem, list(active), name, noise) is None]
    return min(failing)[1] if failing else None


def _contribution(coef: float, column: np.ndarray, flux: float) -> float:
    return abs(coef) * float(np.sqrt(np.mean(column * column))) / flux if flux > 0 else 0.0
