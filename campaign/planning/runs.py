"""The value types of a plan: a run, its conditions, the manual steps between runs.

Kept apart from the algorithms (plan.py expands and orders, predict.py simulates, limits.py
checks) so that each of those imports these types, and none imports another's module for them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

RunKind = Literal["sweep", "open_circuit", "offline_generator"]
RUN_ID_PREFIX = {"sweep": "sweep", "open_circuit": "open", "offline_generator": "offline"}


@dataclass(frozen=True)
class Conditions:
    """What a run holds constant; None where it does not apply to the run's kind."""

    frequency_hz: float | None = None
    amplitude_m: float | None = None
    load_ohm: float | None = None
    """None on a hydraulic run = open circuit."""
    accumulator_l: float | None = None
    drive_speed_rpm: float | None = None

    def as_dict(self) -> dict[str, float]:
        """The conditions that apply, under their unit-named keys."""
        return {key: value for key, value in self.__dict__.items() if value is not None}


def known(value: float | None, name: str) -> float:
    """A condition the run's kind always has (a plan builds no run without it); ValueError if missing."""
    if value is None:
        raise ValueError(f"the run's conditions have no {name}")
    return value


@dataclass(frozen=True)
class Run:
    run_id: str
    kind: RunKind
    conditions: Conditions
    repetition: int
    settle_s: float
    record_s: float
    blocks: tuple[str, ...]
    """The campaign blocks that asked for this run."""
    rest_s: float = 0.0
    """Recorded at rest before the motion (0: none; offline runs have none)."""

    @property
    def duration_s(self) -> float:
        return self.rest_s + self.settle_s + self.record_s

    @property
    def is_offline(self) -> bool:
        return self.kind == "offline_generator"


@dataclass(frozen=True)
class ManualStep:
    """Something the operator does by hand before the runs that follow it."""

    step_id: str
    action: Literal["fit_accumulator", "offline_setup"]
    label: str
    """A few words for a table row."""
    instruction: str
    accumulator_l: float | None = None


Entry = Run | ManualStep
