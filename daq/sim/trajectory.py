"""The simulated actuator's motion: displacement, velocity and acceleration per sample.

A trajectory is a queue of segments played one after the other (docs/can-protocol.md,
"Actuator"): positioning moves, the commanded excitation (model.Sine, or a profile
differentiated as model.MeasuredDisplacement does, so the rig moves as the model's
experiments assume), decelerations at a fixed rate, and holding still, which ends
every plan.
"""

from __future__ import annotations

import math
import sys
from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np

DECELERATION_M_S2 = 50.0
"""HOLD and STOP decelerate at this rate."""
POSITIONING_SPEED_M_S = 0.02
"""Peak speed of moves to a start position or back to mid-stroke."""

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]


class Segment(Protocol):
    @property
    def duration_s(self) -> float:
        """math.inf for a segment that lasts until replaced."""

    def sample(self, tau_s: np.ndarray) -> Samples:
        """Displacement, velocity, acceleration at times since the segment began."""


class Excitation(Protocol):
    def sample(self, t: np.ndarray) -> Samples: ...


@dataclass(frozen=True)
class Still:
    position_m: float
    duration_s: float = math.inf

    def sample(self, tau_s: np.ndarray) -> Samples:
        x = np.full(tau_s.shape, self.position_m)
        return x, np.zeros_like(x), np.zeros_like(x)


@dataclass(frozen=True)
class Move:
    """From rest to rest along half a cosine, peak speed POSITIONING_SPEED_M_S."""

    start_m: float
    end_m: float

    @property
    def duration_s(self) -> float:
        return math.pi * abs(self.end_m - self.start_m) / (2 * POSITIONING_SPEED_M_S)

    def sample(self, tau_s: np.ndarray) -> Samples:
        span = self.end_m - self.start_m
        w = math.pi / self.duration_s
        return (self.start_m + span * (1 - np.cos(w * tau_s)) / 2,
                span * w / 2 * np.sin(w * tau_s),
                span * w * w / 2 * np.cos(w * tau_s))


@dataclass(frozen=True)
class Decelerate:
    position_m: float
    velocity_m_s: float

    @property
    def duration_s(self) -> float:
        return abs(self.velocity_m_s) / DECELERATION_M_S2

    def sample(self, tau_s: np.ndarray) -> Samples:
        a = -math.copysign(DECELERATION_M_S2, self.velocity_m_s)
        return (self.position_m + self.velocity_m_s * tau_s + a * tau_s**2 / 2,
                self.velocity_m_s + a * tau_s,
                np.full(tau_s.shape, a))


@dataclass(frozen=True)
class Play:
    excitation: Excitation
    duration_s: float = math.inf

    def sample(self, tau_s: np.ndarray) -> Samples:
        return self.excitation.sample(tau_s)


@dataclass(frozen=True, eq=False)
class Sampled:
    """A displacement series with its velocity and acceleration, linear between samples."""

    sample_rate_hz: float
    displacement_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray

    @property
    def duration_s(self) -> float:
        return (len(self.displacement_m) - 1) / self.sample_rate_hz

    def sample(self, tau_s: np.ndarray) -> Samples:
        position = np.clip(tau_s * self.sample_rate_hz, 0, len(self.displacement_m) - 1)
        below = np.minimum(position.astype(np.int64), len(self.displacement_m) - 2)
        weight = position - below
        return tuple(series[below] * (1 - weight) + series[below + 1] * weight
                     for series in (self.displacement_m, self.velocity_m_s, self.acceleration_m_s2))


def _end_position_m(segment: Segment) -> float:
    """Where a segment ends: a move exactly at its target (so a later plan starts from
    the same position to the last bit, however the move was entered)."""
    if isinstance(segment, Move):
        return segment.end_m
    return float(segment.sample(np.array([segment.duration_s]))[0][0])


def positioning(start_m: float, end_m: float) -> list[Segment]:
    """A move from rest at start_m to rest at end_m; nothing if already there."""
    return [Move(start_m, end_m)] if abs(end_m - start_m) > 1e-9 else []


class Trajectory:
    """Plays segments sample by sample; `plan` replaces whatever is playing, `restart`
    plays the present plan again from its beginning."""

    def __init__(self, position_m: float, sample_rate_hz: float):
        self.dt = 1.0 / sample_rate_hz
        self._segments: deque[Segment] = deque([Still(position_m)])
        self._plan: tuple[Segment, ...] = tuple(self._segments)
        self._plan_start = (position_m, 0.0)
        self._elapsed_samples = 0
        self.position_m = position_m
        self.velocity_m_s = 0.0

    @property
    def settled(self) -> bool:
        """Only holding still is left to play."""
        return isinstance(self._segments[0], Still)

    def plan(self, segments: list[Segment]) -> None:
        """From the present sample on, play `segments`, then hold still where they end."""
        self._segments = deque(segments)
        self._elapsed_samples = 0
        if not segments or not math.isinf(segments[-1].duration_s):
            self._segments.append(Still(_end_position_m(segments[-1]) if segments else self.position_m))
        self._plan = tuple(self._segments)
        self._plan_start = (self.position_m, self.velocity_m_s)

    def restart(self) -> None:
        """Play the present plan again from its first sample, from where it began; once
        settled, hold still where it is."""
        if self.settled:
            self._plan = (self._segments[0],)
            self._plan_start = (self.position_m, 0.0)
        self._segments = deque(self._plan)
        self._elapsed_samples = 0
        self.position_m, self.velocity_m_s = self._plan_start

    def next(self, n: int) -> Samples:
        """The next n samples (sample k lies (k + 1) dt after the last one played)."""
        parts = []
        while n > 0:
            left = self._samples_left(self._segments[0])
            if left == 0:
                self._segments.popleft()
                self._elapsed_samples = 0
                continue
            take = min(n, left)
            tau_s = (self._elapsed_samples + 1 + np.arange(take)) * self.dt
            parts.append(self._segments[0].sample(tau_s))
            self._elapsed_samples += take
            n -= take
        x, v, a = (np.concatenate(p) for p in zip(*parts))
        self.position_m, self.velocity_m_s = float(x[-1]), float(v[-1])
        return x, v, a

    def _samples_left(self, segment: Segment) -> int:
        if math.isinf(segment.duration_s):
            return sys.maxsize
        return math.floor(segment.duration_s / self.dt + 1e-9) - self._elapsed_samples
