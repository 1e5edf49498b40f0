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

These intervals cover random error only; a bias from a wrong fixed parameter (the return
pressure, say) is not in them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import stats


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


def effective_sample_size(residual_blocks: Sequence[np.ndarray]) -> float:
    """sum of n / tau over independent blocks (one block per run)."""
    return float(sum(b.size / integrated_autocorrelation_time(b) for b in residual_blocks if b.size))


def ci95_from_jacobian(
    values: np.ndarray, jacobian: np.ndarray, residual_blocks: Sequence[np.ndarray]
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


def linear_fit(
    regressors: Sequence[np.ndarray], target: np.ndarray, blocks: Sequence[slice]
) -> tuple[np.ndarray, list[tuple[float, float]], np.ndarray]:
    """Least squares of target = sum_j c_j regressor_j (no intercept unless a regressor
    is constant); blocks cut the samples into runs for the autocorrelation.

    Returns the coefficients, their 95 % intervals and the residuals.
    """
    x = np.column_stack(regressors)
    coefficients, *_ = np.linalg.lstsq(x, target, rcond=None)
    residuals = target - x @ coefficients
    ci = ci95_from_jacobian(coefficients, -x, [residuals[b] for b in blocks])
    return coefficients, ci, residuals


def stacked(parts: Sequence[Sequence[np.ndarray]]) -> tuple[list[np.ndarray], list[slice]]:
    """Concatenate per-run columns [(col_a, col_b, ...), ...] into columns and run slices."""
    lengths = [len(columns[0]) for columns in parts]
    edges = np.r_[0, np.cumsum(lengths)]
    columns = [np.concatenate([p[j] for p in parts]) for j in range(len(parts[0]))]
    return columns, [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
