"""Confidence intervals for fits to densely sampled, autocorrelated residuals.

A 10 kHz series (200 Hz after the analysis filter) holds far fewer independent samples
than points: the residuals of a fit to it are correlated over many samples (filtering,
unmodelled slow effects). The interval from the Jacobian, s^2 (J^T J)^-1, assumes
independent residuals and would be too narrow by the square root of the integrated
autocorrelation time tau. Here tau is estimated per run (Geyer's initial positive
sequence: sum the autocorrelation in adjacent pairs while the pair sums stay positive),
the effective sample size is n_eff = sum over runs of n_run / tau_run, and the covariance
is inflated by n / n_eff. The 95 % quantile is Student's t with n_eff - p degrees of
freedom.

That interval sees the random error within runs only. Model-form error (a term the fit
lacks, a rig that is not the model) moves each run's estimate its own way, so the fits
also compute the between-run interval, the cluster-robust ("sandwich") covariance with
the runs as clusters,

    cov = G/(G-1) (J^T J)^-1 [sum_g (J_g^T r_g)(J_g^T r_g)^T] (J^T J)^-1,

with Student's t at G - 1 degrees of freedom (the analytic form of the run-level
jackknife), and report, per parameter, the wider of the two (ci95). With fewer than
MIN_RUNS_BETWEEN runs the between-run scatter cannot be estimated and the within-run
interval stands alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import optimize, stats

MIN_RUNS_BETWEEN = 3


def integrated_autocorrelation_time(residuals: np.ndarray) -> float:
    """tau = 1 + 2 sum_k rho_k, summed over Geyer's initial positive sequence (>= 1)."""
    r = np.asarray(residuals, dtype=float) - np.mean(residuals)
    n = r.size
    if n < 4 or not np.any(r):
        return 1.0
    spectrum = np.fft.rfft(r, 2 * n)
    acov = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    rho = acov / acov[0]
    pairs = rho[: 2 * (n // 2)].reshape(-1, 2).sum(axis=1)
    positive = np.flatnonzero(pairs <= 0)
    m = positive[0] if positive.size else pairs.size
    return max(1.0, 2.0 * float(pairs[:m].sum()) - 1.0)


def lag_one_independent_fraction(residual: np.ndarray, block_sizes: Sequence[int], *, demean: bool,
                                 max_rho: float) -> float:
    """N_eff / N of residual blocks (residual in consecutive blocks of block_sizes, one a run
    and channel) taken as AR(1) noise: (1 - rho) / (1 + rho), rho their lag-one
    autocorrelation pooled over the blocks (each block less its mean if demean), within
    [0, max_rho]. Cheaper than Geyer's sum (``integrated_autocorrelation_time``) on the
    diagnosis's long residuals of decimated, nearly independent samples, where the first lag
    is what is left."""
    num = den = 0.0
    start = 0
    for size in block_sizes:
        e = residual[start:start + size]
        start += size
        if demean:
            e = e - e.mean()
        num += float(e[1:] @ e[:-1])
        den += float(e @ e)
    rho = min(max(num / den if den > 0 else 0.0, 0.0), max_rho)
    return (1.0 - rho) / (1.0 + rho)


def effective_sample_size(residual_blocks: Sequence[np.ndarray]) -> float:
    """sum of n / tau over independent blocks (one block per run)."""
    return float(sum(b.size / integrated_autocorrelation_time(b) for b in residual_blocks if b.size))


def ci95_from_jacobian(
    values: Sequence[float] | np.ndarray, jacobian: np.ndarray, residual_blocks: Sequence[np.ndarray]
) -> list[tuple[float, float]]:
    """95 % intervals of least-squares values from the Jacobian of the residuals."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    jac = np.atleast_2d(np.asarray(jacobian, dtype=float))
    residuals = np.concatenate(residual_blocks)
    n, p = jac.shape
    n_eff = min(float(n), effective_sample_size(residual_blocks))
    dof = max(n_eff - p, 1.0)
    variance = float(residuals @ residuals) / max(n - p, 1)
    covariance = variance * np.linalg.pinv(jac.T @ jac) * (n / n_eff)
    half = stats.t.ppf(0.975, dof) * np.sqrt(np.diag(covariance))
    return [(float(v - h), float(v + h)) for v, h in zip(values, half)]


def ci95_between_runs(
    values: np.ndarray, jacobian: np.ndarray, residual_blocks: Sequence[np.ndarray]
) -> list[tuple[float, float]] | None:
    """95 % intervals from the scatter between runs (cluster-robust covariance, one
    cluster per block); None with fewer than MIN_RUNS_BETWEEN blocks."""
    blocks = [b for b in residual_blocks]
    g = sum(1 for b in blocks if b.size)
    if g < MIN_RUNS_BETWEEN:
        return None
    values = np.atleast_1d(np.asarray(values, dtype=float))
    jac = np.atleast_2d(np.asarray(jacobian, dtype=float))
    bread = np.linalg.pinv(jac.T @ jac)
    edges = np.r_[0, np.cumsum([b.size for b in blocks])]
    scores = np.array([jac[a:z].T @ r for a, z, r in zip(edges[:-1], edges[1:], blocks) if r.size])
    covariance = g / (g - 1) * bread @ (scores.T @ scores) @ bread
    half = stats.t.ppf(0.975, g - 1) * np.sqrt(np.maximum(np.diag(covariance), 0.0))
    return [(float(v - h), float(v + h)) for v, h in zip(values, half)]


def ci95(values: np.ndarray, jacobian: np.ndarray, residual_blocks: Sequence[np.ndarray]) -> list[tuple[float, float]]:
    """Per parameter the wider of the within-run (ci95_from_jacobian) and the between-run
    (ci95_between_runs) 95 % interval, centred on the value."""
    within = ci95_from_jacobian(values, jacobian, residual_blocks)
    between = ci95_between_runs(values, jacobian, residual_blocks)
    if between is None:
        return within
    return [w if w[1] - w[0] >= b[1] - b[0] else b for w, b in zip(within, between)]


def linear_fit(
    regressors: Sequence[np.ndarray], target: np.ndarray, blocks: Sequence[slice],
    bounds: tuple[Sequence[float], Sequence[float]] | None = None,
) -> tuple[np.ndarray, list[tuple[float, float]], np.ndarray]:
    """Least squares of target = sum_j c_j regressor_j (no intercept unless a regressor
    is constant), each c_j within bounds (lower, upper) if given (scipy's lsq_linear);
    blocks cut the samples into runs for the autocorrelation and the between-run scatter.

    Returns the coefficients, their 95 % intervals (ci95) and the residuals.
    """
    x = np.column_stack(regressors)
    coefficients = bounded_lstsq(x, target, bounds)
    residuals = target - x @ coefficients
    ci = ci95(coefficients, -x, [residuals[b] for b in blocks])
    return coefficients, ci, residuals


def bounded_lstsq(x: np.ndarray, target: np.ndarray, bounds: tuple[Sequence[float], Sequence[float]] | None) -> np.ndarray:
    """argmin |x c - target| with lower <= c <= upper (plain least squares without bounds
    or when the plain optimum is inside them)."""
    coefficients, *_ = np.linalg.lstsq(x, target, rcond=None)
    if bounds is None:
        return coefficients
    lower, upper = np.asarray(bounds[0], float), np.asarray(bounds[1], float)
    if np.all(coefficients >= lower) and np.all(coefficients <= upper):
        return coefficients
    scale = np.maximum(np.linalg.norm(x, axis=0), np.finfo(float).tiny)
    result = optimize.lsq_linear(x / scale, target, bounds=(lower * scale, upper * scale), method="bvls")
    return np.clip(result.x / scale, lower, upper)


def stacked(parts: Sequence[Sequence[np.ndarray]]) -> tuple[list[np.ndarray], list[slice]]:
    """Concatenate per-run columns [(col_a, col_b, ...), ...] into columns and run slices."""
    lengths = [len(columns[0]) for columns in parts]
    edges = np.r_[0, np.cumsum(lengths)]
    columns = [np.concatenate([p[j] for p in parts]) for j in range(len(parts[0]))]
    return columns, [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
