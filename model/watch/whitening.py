"""Features made comparable: centred on the good cycles' mean and whitened with their
covariance, so that what the features share (one noisy sample feeds several of them, the
channels' noise is correlated through the rig's dynamics) does not count twice.

With few good cycles for many features, the sample covariance is poor (singular below as
many cycles as features), so it is shrunk towards its diagonal by the Ledoit-Wolf
intensity (Ledoit and Wolf, J. Multivariate Anal. 88 (2004) 365-411), estimated from the
cycles themselves: the correlation matrix R of the standardised features becomes
s I + (1 - s) R.

A whitening judged on the cycles it was estimated from flatters them (each pulled the
mean and covariance its way); ``left_out`` whitens each good cycle with the others only,
so the null statistics the thresholds are calibrated on (thresholds.py) are those of a
cycle the reference never saw.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MIN_CYCLES = 8


@dataclass(frozen=True)
class Whitening:
    """z = L^-1 ((f - mean) / scale), with L L^T the shrunk correlation of the good cycles."""

    mean: np.ndarray = field(repr=False)
    scale: np.ndarray = field(repr=False)
    inverse_cholesky: np.ndarray = field(repr=False)
    shrinkage: float

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Whitened features: one vector (d,) or rows (n, d)."""
        standard = (np.asarray(features) - self.mean) / self.scale
        return np.asarray(standard @ self.inverse_cholesky.T)

    def direction(self, signature: np.ndarray) -> np.ndarray:
        """A change of the features (a signature) in whitened coordinates: no centring."""
        return np.asarray(self.inverse_cholesky @ (np.asarray(signature) / self.scale))


def whitening(good: np.ndarray) -> Whitening:
    """The whitening of good cycles' features (n, d), n >= MIN_CYCLES."""
    n = good.shape[0]
    if n < MIN_CYCLES:
        raise ValueError(f"{n} good cycles are too few to whiten the features: at least {MIN_CYCLES}")
    mean = good.mean(axis=0)
    scale = good.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    standard = (good - mean) / scale
    correlation, shrinkage = _shrunk(standard)
    inverse = np.linalg.inv(np.linalg.cholesky(correlation))
    return Whitening(mean, scale, inverse, shrinkage)


def left_out(good: np.ndarray) -> tuple[Whitening, ...]:
    """The whitening of the other n - 1 good cycles, for each of them."""
    return tuple(whitening(np.delete(good, i, axis=0)) for i in range(good.shape[0]))


def _shrunk(standard: np.ndarray) -> tuple[np.ndarray, float]:
    """Ledoit-Wolf: the sample correlation shrunk towards the identity, and the intensity."""
    n, d = standard.shape
    sample = standard.T @ standard / n
    target = np.eye(d) * np.trace(sample) / d
    distance = float(np.sum((sample - target) ** 2))
    spread = sum(float(np.sum((np.outer(x, x) - sample) ** 2)) for x in standard) / n ** 2
    intensity = 1.0 if distance == 0 else min(1.0, spread / distance)
    return intensity * target + (1.0 - intensity) * sample, intensity
