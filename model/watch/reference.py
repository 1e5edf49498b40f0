"""The reference a watch compares each cycle with, learnt from the run's good cycles: the
features' whitening (whitening.py), each cause's signature (signatures.py) and its
whitened direction, and the warn and stop thresholds (thresholds.py).

Because the reference is the run's own good cycles, a model that is off by a steady amount
(no model matches a rig exactly) sets no alarm: the watch looks for change against them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from model.parameters import ParameterSet
from model.watch.cycles import Cycle
from model.watch.features import feature_names
from model.watch.settings import Settings
from model.watch.signatures import DIRECTIONS, Direction, signatures
from model.watch.statistics import Projection, basis, projection, wilson_hilferty
from model.watch.thresholds import Thresholds, calibrate
from model.watch.whitening import Whitening, left_out, whitening

NOISY_FACTOR = 2.0
TRANSIENT_Z = 8.0
"""A good cycle with a feature this many robust standard deviations (1.4826 x the median
absolute deviation) from the good cycles' median is left out of the reference. The first
cycles of a run started from rest are still settling (helper-7's CAN-path run, seed 5:
cycle 0 at 76 and cycle 1 at 22 robust standard deviations, the others at most 3.7); taken as good,
cycle 0's left-out chi-squared of 3522 made the moment-matched chi-squared threshold
20055 against a median of 7 on the watched cycles, so the chi-squared could never warn,
and the transient widened the covariance every CUSUM is whitened by. For normal noise a
deviation of 8 in any of 40 features of 60 cycles has a chance of 2.9e-12
(1 - (1 - 2 Q(8))^2400)."""


@dataclass(frozen=True)
class Reference:
    channels: tuple[str, ...]
    features: tuple[str, ...]
    whitening: Whitening
    directions: tuple[Direction, ...]
    signatures: np.ndarray = field(repr=False)
    """(m, d) per unit step of each direction."""
    projection: Projection
    noise_step: np.ndarray = field(repr=False)
    """(m,) each direction's per-cycle noise, in its parameter's unit: the step that moves
    its CUSUM's input by one of its own per-cycle standard deviations."""
    warn: Thresholds
    stop: Thresholds
    k: float
    k_unexplained: float
    noise_std: dict[str, float] = field(repr=False)
    """Each channel's sample noise, the median over the good cycles (model/comparison/noise.py)."""
    settling: tuple[int, ...] = ()
    """The good cycles (their index among them) left out as still settling (``settled``)."""

    def noisy(self, cycle: Cycle) -> tuple[str, ...]:
        """The channels whose sample noise in this cycle is over NOISY_FACTOR times the good
        cycles': a sensor's noise burst, which says nothing about the rig, so the cycle is
        not judged (it would otherwise swamp every statistic)."""
        return tuple(c for c in self.channels if cycle.prepared.noise_std[c] > NOISY_FACTOR * self.noise_std[c])

    def noise_of(self, mechanism: str, parameter: str) -> float:
        """The per-cycle noise of one direction, in its parameter's unit (its unit step: the
        direction's signature one per-cycle standard deviation long)."""
        for d, noise in zip(self.directions, self.noise_step):
            if (d.mechanism, d.parameter) == (mechanism, parameter):
                return float(noise)
        raise KeyError(f"no direction {mechanism}({parameter}) in the reference")


def _null(matrix: np.ndarray, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each good cycle as a new cycle would be seen: whitened, with the signatures, by the
    other good cycles alone; its whitened features (n, d), their components along the
    signatures (n, m) and the unexplained part (n, d)."""
    zs, along, rest = [], [], []
    for i, white in enumerate(left_out(matrix)):
        z = white(matrix[i])
        units, unexplained = basis(np.array([white.direction(s) for s in raw]))
        zs.append(z)
        along.append(units @ z)
        rest.append(unexplained @ z)
    return np.array(zs), np.array(along), np.array(rest)


def reference(params: ParameterSet, good: Sequence[Cycle], frequency_hz: float, settings: Settings) -> Reference:
    """The reference from the good cycles (all of the same channels)."""
    channels = good[0].prepared.channels
    raw = signatures(params, good[-settings.signature_cycles:], DIRECTIONS)
    noise = {c: float(np.median([g.prepared.noise_std[c] for g in good])) for c in channels}
    return reference_of(np.array([c.features for c in good]), raw, DIRECTIONS, channels, noise, frequency_hz, settings)


def settled(matrix: np.ndarray) -> np.ndarray:
    """Which good cycles' features (n, d) all lie within ``TRANSIENT_Z`` robust standard
    deviations of the good cycles' median (a feature with no spread among them is not read)."""
    median = np.median(matrix, axis=0)
    spread = 1.4826 * np.median(np.abs(matrix - median), axis=0)
    read = spread > 0
    deviation = np.abs(matrix[:, read] - median[read]) / spread[read]
    return np.all(deviation <= TRANSIENT_Z, axis=1)


def reference_of(matrix: np.ndarray, raw: np.ndarray, directions: Sequence[Direction], channels: tuple[str, ...],
                 noise_std: dict[str, float], frequency_hz: float, settings: Settings) -> Reference:
    """The reference from good cycles' features (n, d) and the directions' signatures (m, d)
    per unit step; a direction whose signature is zero (a channel not recorded) is left out,
    and so is a good cycle that is still settling (``settled``)."""
    steady = settled(matrix)
    matrix = matrix[steady]
    white = whitening(matrix)
    whitened = np.array([white.direction(s) for s in raw])
    lengths = np.linalg.norm(whitened, axis=1)
    keep = lengths > 0
    kept = tuple(d for d, k in zip(directions, keep) if k)
    null_z, null_directional, null_residual = _null(matrix, raw[keep])
    proj = projection(whitened[keep], null_directional, null_residual)
    null_unexplained = wilson_hilferty(np.sum((null_residual / proj.unexplained_spread) ** 2, axis=1),
                                       max(1, proj.unexplained_dimensions))
    k_unexplained = proj.unexplained_k(settings.unexplained_shift)
    warn, stop = calibrate(np.sum(null_z ** 2, axis=1), null_directional / proj.spread, null_unexplained,
                           settings.k, k_unexplained,
                           (settings.cycles(settings.warn_hours, frequency_hz),
                            settings.cycles(settings.stop_hours, frequency_hz)), settings.seed)
    steps = np.array([abs(d.step) for d in kept])
    return Reference(channels, feature_names(channels), white, kept, raw[keep], proj,
                     steps * proj.spread / lengths[keep], warn, stop, settings.k, k_unexplained, noise_std,
                     tuple(int(i) for i in np.flatnonzero(~steady)))
