"""The watch over a recorded run: its cycles compared one by one (cycles.py), the first
``Settings.good_cycles`` judged taken as the reference (reference.py), the rest fed to the
detector (detector.py) until a stop, as the live watch would have done."""

from __future__ import annotations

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
            "cycles_skipped": list(self.skipped),
            "cycles_noisy": {str(k): list(v) for k, v in self.noisy.items()},
            "stopped": self.stopped,
            "thresholds": {"warn": _thresholds(self.steps[0].warn) if self.steps else {},
                           "stop": _thresholds(self.steps[0].stop) if self.steps else {}},
            "shrinkage": round(ref.whitening.shrinkage, 4),
            "noise_step": {d.name: float(n) for d, n in zip(ref.directions, ref.noise_step)},
        }


def _thresholds(by_statistic: dict[str, float]) -> dict[str, float]:
    return {name: round(value, 4) for name, value in by_statistic.items()}


def watch_run(params: ParameterSet, run: MeasuredRun, settings: Settings = Settings()) -> RunWatch:
    """The watch replayed over one recorded periodic run. Raises TooShort when the run has
    no cycle left after its good ones."""
    if run.frequency_hz is None:
        raise ValueError(f"run {run.run_id} has no excitation frequency: the watch compares whole excitation cycles")
    good: list[Cycle] = []
    skipped: list[int] = []
    detector: Detector | None = None
    steps: list[Step] = []
    noisy: dict[int, tuple[str, ...]] = {}
    for k, cycle in enumerate(cycles(params, run)):
        if cycle is None:
            skipped.append(k)
            continue
        if detector is None:
            good.append(cycle)
            if len(good) == settings.good_cycles:
                detector = Detector(reference(params, good, run.frequency_hz, settings))
            continue
        if burst := detector.reference.noisy(cycle):
            noisy[cycle.index] = burst
            continue
        steps.append(detector.update(cycle.index, cycle.features))
        if detector.stopped:
            break
    if detector is None:
        raise TooShort(f"run {run.run_id}: {len(good)} whole cycles judged, the watch learns from the first "
                       f"{settings.good_cycles} and needs more after them")
    return RunWatch(run.run_id, settings.good_cycles, detector.reference, tuple(steps), tuple(skipped), noisy)
