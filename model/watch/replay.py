"""The watch over a run's cycles (``Watcher``): the first ``Settings.good_cycles`` judged
taken as the reference (reference.py), the rest fed to the detector (detector.py) until a
stop; and replayed over a recorded run (``watch_run``), as the live watch would have done."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from model.comparison.measured_run import MeasuredRun
from model.parameters import ParameterSet
from model.watch.cycles import Cycle, cycles
from model.watch.detector import Detector, Event, Step
from model.watch.reference import Reference, reference
from model.watch.settings import Settings


class TooShort(ValueError):
    """A run with fewer cycles than the watch needs to learn its reference."""


@dataclass(frozen=True)
class RunWatch:
    run_id: str
    good_cycles: int
    reference: Reference
    steps: tuple[Step, ...] = field(repr=False)
    skipped: tuple[int, ...]
    """Cycles too gappy to judge."""
    noisy: dict[int, tuple[str, ...]]
    """Cycles not judged for a noise burst, and the channels it was on."""

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(e for s in self.steps for e in s.events)

    @property
    def stopped(self) -> bool:
        return any(e.action == "stop" for e in self.events)

    def to_json(self) -> dict[str, Any]:
        ref = self.reference
        return {
            "events": [e.to_json() for e in self.events],
            "cycles_watched": len(self.steps), "good_cycles": self.good_cycles,
            "good_cycles_settling": list(ref.settling),
            "cycles_skipped": list(self.skipped),
            "cycles_noisy": {str(k): list(v) for k, v in self.noisy.items()},
            "stopped": self.stopped,
            "thresholds": {"warn": _thresholds(self.steps[0].warn) if self.steps else {},
                           "stop": _thresholds(self.steps[0].stop) if self.steps else {}},
            "shrinkage": round(ref.whitening.shrinkage, 4),
            "noise_step": {d.name: float(n) for d, n in zip(ref.directions, ref.noise_step)},
        }


def _thresholds(by_statistic: dict[str, float]) -> dict[str, float]:
    """The finite thresholds (the chi-squared has no stop threshold: it only warns)."""
    return {name: round(value, 4) for name, value in by_statistic.items() if math.isfinite(value)}


class Watcher:
    """One run's watch, fed its cycles in order (the replay here, the live watch in
    campaign/execution/watching.py): the first good_cycles judged become the reference,
    the later ones step the detector; a cycle with a noise burst is set aside."""

    def __init__(self, params: ParameterSet, frequency_hz: float, settings: Settings) -> None:
        self.params, self.frequency_hz, self.settings = params, frequency_hz, settings
        self.good: list[Cycle] = []
        self.detector: Detector | None = None
        self.skipped: list[int] = []
        self.noisy: dict[int, tuple[str, ...]] = {}
        self.steps: list[Step] = []

    @property
    def stopped(self) -> bool:
        return self.detector is not None and self.detector.stopped

    def feed(self, index: int, cycle: Cycle | None) -> Step | None:
        """One cycle (None: too gappy to judge); its statistics once the reference is learnt."""
        if cycle is None:
            self.skipped.append(index)
            return None
        if self.detector is None:
            self.good.append(cycle)
            if len(self.good) == self.settings.good_cycles:
                self.detector = Detector(reference(self.params, self.good, self.frequency_hz, self.settings))
                self.good = []
            return None
        if burst := self.detector.reference.noisy(cycle):
            self.noisy[cycle.index] = burst
            return None
        step = self.detector.update(cycle.index, cycle.features)
        self.steps.append(step)
        return step


def watch_run(params: ParameterSet, run: MeasuredRun, settings: Settings = Settings()) -> RunWatch:
    """The watch replayed over one recorded periodic run. Raises TooShort when the run has
    no cycle left after its good ones."""
    if run.frequency_hz is None:
        raise ValueError(f"run {run.run_id} has no excitation frequency: the watch compares whole excitation cycles")
    watcher = Watcher(params, run.frequency_hz, settings)
    for k, cycle in enumerate(cycles(params, run)):
        watcher.feed(k, cycle)
        if watcher.stopped:
            break
    if watcher.detector is None:
        raise TooShort(f"run {run.run_id}: {len(watcher.good)} whole cycles judged, the watch learns from the first "
                       f"{settings.good_cycles} and needs more after them")
    return RunWatch(run.run_id, settings.good_cycles, watcher.detector.reference, tuple(watcher.steps),
                    tuple(watcher.skipped), watcher.noisy)
