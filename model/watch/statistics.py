"""The watch's statistics, one step per cycle, on whitened features z (whitening.py).
Every function takes arrays with any leading batch shape, so the live watch (one cycle at
a time) and the bootstrap that calibrates its thresholds (many streams at once,
thresholds.py) run the same code.

- chi-squared: |z|^2, for a gross departure in a single cycle;
- one-sided CUSUMs (Page, Biometrika 41 (1954) 100-115) along each candidate cause's
  whitened signature u_j, both ways: S = max(0, S + x - k) with x = +-u_j . z, which
  accumulate a small persistent shift that no single cycle shows; k is half the shift
  they are tuned to detect soonest;
- a multivariate CUSUM (Crosier, Technometrics 30 (1988) 291-303) on the part of z no
  signature spans: C = |S + r|, S = (S + r)(1 - k / C) if C > k, else 0; a departure no
  candidate explains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Projection:
    """Whitened features onto the causes' unit signatures and onto what they leave."""

    units: np.ndarray = field(repr=False)
    """(m, d): each cause's whitened signature, unit length."""
    unexplained: np.ndarray = field(repr=False)
    """(d, d): the orthogonal projector onto the complement of the signatures' span."""
    spread: np.ndarray = field(repr=False)
    """(m,): the spread of u_j . z over good cycles each whitened without itself: each
    CUSUM's input is divided by it, so that every one steps in its own per-cycle noise.
    (It is not 1: the shrinkage lifts the covariance's smallest eigenvalues, so a
    signature that lies where the good cycles scatter little is whitened by too much.)"""
    unexplained_spread: float
    """The root-mean-square of the unexplained part's components over those cycles."""

    @property
    def unexplained_dimensions(self) -> int:
        return int(round(float(np.trace(self.unexplained))))

    def directional(self, z: np.ndarray) -> np.ndarray:
        """(..., 2m): u_j . z for every cause, then -u_j . z: the one-sided CUSUMs' inputs."""
        t = (z @ self.units.T) / self.spread
        return np.concatenate([t, -t], axis=-1)

    def residual(self, z: np.ndarray) -> np.ndarray:
        """(..., d): the part of z no cause's signature spans."""
        return np.asarray(z @ self.unexplained.T) / self.unexplained_spread


def basis(directions: np.ndarray, rank_tolerance: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Whitened signatures (m, d), no row of zeros, as unit directions (m, d) and the
    orthogonal projector (d, d) onto the complement of their span."""
    norms = np.linalg.norm(directions, axis=1)
    if np.any(norms == 0):
        raise ValueError("a signature of zero length has no direction")
    units = directions / norms[:, None]
    _, singular, vt = np.linalg.svd(units, full_matrices=True)
    rank = int(np.sum(singular > rank_tolerance * singular[0]))
    complement = vt[rank:]
    return units, complement.T @ complement


def projection(directions: np.ndarray, null_directional: np.ndarray, null_residual: np.ndarray) -> Projection:
    """The projection for whitened signatures (m, d), its spreads from the null statistics
    of good cycles each whitened without itself: u_j . z (n, m) and the unexplained part (n, d)."""
    units, unexplained = basis(directions)
    spread = np.std(null_directional, axis=0)
    dims = max(1, int(round(float(np.trace(unexplained)))))
    unexplained_spread = float(np.sqrt(np.sum(null_residual ** 2) / (null_residual.shape[0] * dims)))
    return Projection(units, unexplained, np.where(spread > 0, spread, 1.0), unexplained_spread or 1.0)


def chi_squared(z: np.ndarray) -> np.ndarray:
    return np.asarray(np.sum(z * z, axis=-1))


def cusum_step(s: np.ndarray, x: np.ndarray, k: float) -> np.ndarray:
    """Page's one-sided CUSUMs, one step: max(0, S + x - k)."""
    return np.maximum(0.0, s + x - k)


def mcusum_step(s: np.ndarray, r: np.ndarray, k: float) -> np.ndarray:
    """Crosier's multivariate CUSUM, one step; s and r (..., d); its statistic is |S|."""
    c = s + r
    norm = np.linalg.norm(c, axis=-1, keepdims=True)
    shrink = np.where(norm > k, 1.0 - k / np.where(norm > 0, norm, 1.0), 0.0)
    return np.asarray(c * shrink)
