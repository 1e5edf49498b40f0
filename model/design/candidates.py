"""Candidate runs of a next campaign, as plain data: what the rig could do next.

A candidate is one run the planner could put in a campaign file: its kind (a sine sweep
point with a load, an open-circuit run, an offline-generator run at an imposed speed),
its conditions and its timing (rest window, settle, record). ``experiment`` is the model
experiment that predicts it from rest over settle + record, the way the rig runs it
(docs/campaign.md: each run starts at rest; the record window follows the settling).
Which candidates are feasible is the campaign's to say (campaign/planning/: the rig's
limits against the planner's prediction); the model side only predicts them.
"""

from __future__ import annotations

from dataclasses import dataclass

from model.excitation import Hold, Sine
from model.experiment import Experiment
from model.vocabulary import BLOCK_KINDS, RUN_KIND_OF_BLOCK

OFFLINE_ACCUMULATOR_L = 0.16
"""The generator is off the hydraulics offline; an Experiment still takes a capacity."""


@dataclass(frozen=True)
class CandidateRun:
    """One run the rig could do next (SI, litres for the accumulator)."""

    kind: str
    accumulator_l: float | None
    frequency_hz: float | None = None
    amplitude_m: float | None = None
    load_ohm: float | None = None
    drive_speed_rad_s: float | None = None
    settle_s: float = 2.0
    record_s: float = 2.0
    rest_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in BLOCK_KINDS:
            raise ValueError(f"kind must be one of {', '.join(BLOCK_KINDS)}; got {self.kind!r}")
        if self.kind == "offline_generator":
            if self.drive_speed_rad_s is None or self.load_ohm is None:
                raise ValueError("an offline_generator candidate needs drive_speed_rad_s and load_ohm")
        elif self.frequency_hz is None or self.amplitude_m is None or self.accumulator_l is None:
            raise ValueError(f"a {self.kind} candidate needs frequency_hz, amplitude_m and accumulator_l")
        if self.kind == "sweep" and self.load_ohm is None:
            raise ValueError("a sweep candidate needs load_ohm (an open circuit is kind open_circuit)")

    @property
    def duration_s(self) -> float:
        """What the run costs on the rig: its rest window, settling and record window."""
        return self.rest_s + self.settle_s + self.record_s

    @property
    def setup(self) -> str:
        """The manual set-up the run needs (campaign/planning/plan.py's groups): the
        accumulator fitted, or the generator on the drive motor."""
        return "offline" if self.kind == "offline_generator" else f"{self.accumulator_l:g} L"

    @property
    def period_s(self) -> float | None:
        return 1.0 / self.frequency_hz if self.frequency_hz else None

    def label(self) -> str:
        """As an engineer reads it: ``sweep 1 Hz 25 mm 20 ohm 0.32 L``."""
        if self.kind == "offline_generator":
            assert self.drive_speed_rad_s is not None
            return f"offline {self.drive_speed_rad_s:.4g} rad/s {self.load_ohm:g} ohm"
        assert self.amplitude_m is not None
        load = "open circuit" if self.load_ohm is None else f"{self.load_ohm:g} ohm"
        return f"{self.kind} {self.frequency_hz:g} Hz {self.amplitude_m * 1e3:g} mm {load} {self.accumulator_l:g} L"


def experiment(run: CandidateRun) -> Experiment:
    """The model experiment of a candidate: from rest over its settling and record window."""
    duration_s = run.settle_s + run.record_s
    if run.kind == "offline_generator":
        return Experiment("offline_generator", Hold(), run.load_ohm, OFFLINE_ACCUMULATOR_L, duration_s,
                          drive_speed_rad_s=run.drive_speed_rad_s)
    assert run.frequency_hz is not None and run.amplitude_m is not None and run.accumulator_l is not None
    excitation = Sine(frequency_hz=run.frequency_hz, amplitude_m=run.amplitude_m)
    return Experiment(RUN_KIND_OF_BLOCK[run.kind], excitation, run.load_ohm, run.accumulator_l, duration_s)
