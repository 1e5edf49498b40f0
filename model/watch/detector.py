"""The watch's decisions, cycle by cycle: each cycle's features against the reference
(reference.py), the statistics stepped (statistics.py), and a warning or a stop when one
crosses its threshold.

Hysteresis: a statistic that warned warns again only after it has come back (a CUSUM to
0, the chi-squared below its warning threshold); a stop ends the watch. In one cycle at
most one warning is raised, for the statistic furthest past its threshold. The
chi-squared warns and never stops: one cycle is never enough to end a run, and the cycle
a change falls inside is a mix of two rigs, whose cause its features name poorly (a
rectifier drop stepping mid-cycle was named motor leakage there); a persistent change
stops through the CUSUMs a cycle or two later, named on the cycles since its onset.

An event names the cause that explains the departure best: the features' mean over the
cycles since the estimated onset, whitened, projected on each cause's direction; the
share of its squared length each explains ranks them. The onset is the cycle after the
alarming CUSUM last stood at 0 (Page's estimate of a change point), the cycle itself for
the chi-squared.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from model.watch.reference import Reference
from model.watch.signatures import GAIN
from model.watch.statistics import chi_squared, cusum_step

CHI_SQUARED, UNEXPLAINED = "chi_squared", "unexplained"
ALTERNATIVE_RATIO = 0.9
"""A cause that explains at least this share of what the best explains is an alternative
the cycle's features cannot tell from it (the motor turns one way, so C_v omega, a Coulomb
torque and a back pressure all load the rotor nearly alike: they explained 0.36, 0.35 and
0.35 of a C_v step)."""


@dataclass(frozen=True)
class Cause:
    mechanism: str
    channel: str | None
    share: float
    """Share of the departure's whitened squared length this cause's direction explains."""


@dataclass(frozen=True)
class Event:
    action: str
    """'warn' or 'stop'."""
    cycle: int
    onset_cycle: int
    statistic: str
    value: float
    threshold: float
    channel: str
    mechanism: str
    alternatives: tuple[str, ...]
    """Causes the features cannot tell from the mechanism named (ALTERNATIVE_RATIO)."""
    ranking: tuple[Cause, ...] = field(repr=False)

    def to_json(self, ranked: int = 5) -> dict[str, Any]:
        """The event under issue 23's keys, with the first `ranked` causes and their shares."""
        return {"action": self.action, "cycle": self.cycle, "onset_cycle": self.onset_cycle,
                "statistic": self.statistic, "value": self.value, "threshold": self.threshold,
                "channel": self.channel, "mechanism": self.mechanism, "alternatives": list(self.alternatives),
                "ranking": [{"mechanism": c.mechanism, "channel": c.channel, "share": round(c.share, 4)}
                            for c in self.ranking[:ranked]]}


@dataclass(frozen=True)
class Step:
    """One cycle's statistics and their thresholds (the live view's strip)."""

    cycle: int
    z: np.ndarray = field(repr=False)
    statistics: dict[str, float]
    warn: dict[str, float]
    stop: dict[str, float]
    events: tuple[Event, ...]


class Detector:
    """The statistics of one run, fed its cycles' features in order."""

    def __init__(self, reference: Reference) -> None:
        self.reference = reference
        names = [d.name for d in reference.directions]
        self.names = (CHI_SQUARED, *(f"cusum+:{n}" for n in names), *(f"cusum-:{n}" for n in names), UNEXPLAINED)
        self._s = np.zeros(2 * len(names))
        self._u = 0.0
        self._zero_at: np.ndarray | None = None
        """Per statistic, the last cycle it stood at 0 (before the first cycle watched: that cycle - 1)."""
        self._armed = np.ones(len(self.names), dtype=bool)
        self._history: list[tuple[int, np.ndarray, np.ndarray]] = []
        """(cycle, whitened features, standardised features) of every cycle so far."""
        self.stopped = False

    def update(self, cycle: int, features: np.ndarray) -> Step:
        """Step every statistic by one cycle's features; the events it raises."""
        ref = self.reference
        if self._zero_at is None:  # a statistic that never falls back to 0 departs from the first cycle watched
            self._zero_at = np.full(len(self.names), cycle - 1)
        z = ref.whitening(features)
        self._history.append((cycle, z, (features - ref.whitening.mean) / ref.whitening.scale))
        self._s = cusum_step(self._s, ref.projection.directional(z), ref.k)
        self._u = float(cusum_step(self._u, ref.projection.unexplained_input(z), ref.k_unexplained))
        values = np.concatenate([[chi_squared(z)], self._s, [self._u]])
        warn = np.concatenate([[ref.warn.chi_squared], ref.warn.cusums, [ref.warn.unexplained]])
        stop = np.concatenate([[np.inf], ref.stop.cusums, [ref.stop.unexplained]])  # the chi-squared only warns
        memoryless = np.zeros(len(self.names), dtype=bool)
        memoryless[0] = True
        back = np.where(memoryless, values <= warn, values == 0.0)
        self._zero_at = np.where(values == 0.0, cycle, self._zero_at)
        self._zero_at[0] = cycle - 1
        events = []
        if not self.stopped and np.any(values > stop):
            events.append(self._event("stop", cycle, values, stop))
            self.stopped = True
        fresh = (values > warn) & self._armed
        if not self.stopped and np.any(fresh):
            events.append(self._event("warn", cycle, np.where(fresh, values, -np.inf), warn))
        self._armed = (self._armed & ~(values > warn)) | back
        return Step(cycle, z, dict(zip(self.names, values.tolist())), dict(zip(self.names, warn.tolist())),
                    dict(zip(self.names, stop.tolist())), tuple(events))

    def _event(self, action: str, cycle: int, values: np.ndarray, thresholds: np.ndarray) -> Event:
        j = int(np.argmax(values / thresholds))
        assert self._zero_at is not None  # an event comes from update, which sets it
        onset = int(self._zero_at[j]) + 1
        ranking = self.ranking(onset)
        top = ranking[0]
        channel = top.channel if top.channel is not None else self._channel(onset)
        alternatives = tuple(dict.fromkeys(c.mechanism for c in ranking[1:]
                                           if c.share >= ALTERNATIVE_RATIO * top.share and c.mechanism != top.mechanism))
        return Event(action, cycle, onset, self.names[j], float(values[j]), float(thresholds[j]), channel,
                     top.mechanism, alternatives, ranking)

    def ranking(self, onset: int) -> tuple[Cause, ...]:
        """The causes, best first, by the share of the mean whitened departure since onset
        each explains (a mechanism with several directions by its best one)."""
        mean = np.mean([z for c, z, _ in self._history if c >= onset], axis=0)
        length = float(mean @ mean) or 1.0
        best: dict[tuple[str, str | None], float] = {}
        for d, u in zip(self.reference.directions, self.reference.projection.units):
            key = (d.mechanism, d.parameter.removeprefix(GAIN) if d.is_gain else None)
            best[key] = max(best.get(key, 0.0), float(u @ mean) ** 2 / length)
        causes = (Cause(m, ch, share) for (m, ch), share in best.items())
        return tuple(sorted(causes, key=lambda c: -c.share))

    def _channel(self, onset: int) -> str:
        """The channel whose features moved most since onset, in their good cycles' spread."""
        ref = self.reference
        standard = np.mean([s for c, _, s in self._history if c >= onset], axis=0)
        per = standard.reshape(len(ref.channels), -1)
        return ref.channels[int(np.argmax(np.sum(per ** 2, axis=1)))]
