"""The watch's statistics, one step per cycle, on whitened features z (whitening.py).
Every function takes arrays with any leading batch shape, so the live watch (one cycle at
a time) and the bootstrap that calibrates its thresholds (many streams at once,
thresholds.py) run the same code.

- chi-squared: |z|^2, for a gross departure in a single cycle;
- one-sided CUSUMs (Page, Biometrika 41 (1954) 100-115) along each candidate cause's
  whitened signature u_j, both ways: S = max(0, S + x - k) with x = +-u_j . z, which
  accumulate a small persistent shift that no single cycle shows; k is half the shift
  they are tuned to detect soonest;
- a one-sided CUSUM on the squared length of the part r of z no signature spans, in q
  dimensions, made near normal by Wilson and Hilferty's cube root (Proc. Natl. Acad. Sci.
  17 (1931) 684-688): x = ((|r|^2 / q)^(1/3) - 1 + 2 / (9 q)) / sqrt(2 / (9 q)); a
  departure no candidate explains raises it. (Crosier's multivariate CUSUM, tried first,
  has no run-length formula to set its threshold for many hours, thresholds.py; the
  squared length standardised without the cube root is skewed, and its CUSUM stopped
  runs with nothing changing.)
"""

from __future__ import annotations

import math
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
        """(..., d): the part of z no cause's signature spans, in its per-dimension spread."""
        return np.asarray(z @ self.unexplained.T) / self.unexplained_spread

    def unexplained_input(self, z: np.ndarray) -> np.ndarray:
        """(...,): the unexplained CUSUM's input, the cube root of |r|^2 / q standardised."""
        r = self.residual(z)
        return wilson_hilferty(np.sum(r * r, axis=-1), max(1, self.unexplained_dimensions))

    def unexplained_k(self, shift: float) -> float:
        """The unexplained CUSUM's reference value: half the rise of its input for a
        departure of shift (per-cycle noise) in the unexplained part."""
        q = max(1, self.unexplained_dimensions)
        return 0.5 * float(wilson_hilferty(np.asarray(q + shift ** 2), q))


def wilson_hilferty(squared_length: np.ndarray, q: int) -> np.ndarray:
    """A chi-squared of q degrees of freedom made near standard normal."""
    c = 2.0 / (9.0 * q)
    return np.asarray((np.cbrt(squared_length / q) - 1.0 + c) / math.sqrt(c))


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


def cusum_step(s: np.ndarray | float, x: np.ndarray, k: float) -> np.ndarray:
    """Page's one-sided CUSUMs, one step: max(0, S + x - k)."""
    return np.maximum(0.0, s + x - k)
