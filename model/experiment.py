"""An experiment: what one run on the rig (or in the model) does."""

from __future__ import annotations

from dataclasses import dataclass

from model.excitation import Excitation, Hold, MeasuredDisplacement, RoadProfile, Sine
from model.run_kinds import RUN_KINDS


@dataclass(frozen=True)
class Experiment:
    """One run: its kind, excitation, load, accumulator and duration.

    kind: sine | road | displacement (a measured series) with a load resistance;
    open_circuit (any excitation, no current); offline_generator (the generator alone at
    drive_speed_rad_s into load_ohm, the paper's Fig 7 set-up).
    load_ohm None means open circuit.
    """

    kind: str
    excitation: Excitation
    load_ohm: float | None
    accumulator_l: float
    duration_s: float
    drive_speed_rad_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in RUN_KINDS:
            raise ValueError(f"kind must be one of {', '.join(RUN_KINDS)}; got {self.kind!r}")
        if not self.duration_s > 0:
            raise ValueError(f"duration_s must be > 0, got {self.duration_s}")
        if not 0.01 <= self.accumulator_l <= 10.0:
            raise ValueError(f"accumulator_l must be in [0.01, 10] L, got {self.accumulator_l}")
        if self.load_ohm is not None and not self.load_ohm > 0:
            raise ValueError(f"load_ohm must be > 0 (or None for open circuit), got {self.load_ohm}")
        expected = {
            "sine": Sine, "road": RoadProfile, "displacement": MeasuredDisplacement,
            "offline_generator": Hold,
        }.get(self.kind)
        if expected is not None and not isinstance(self.excitation, expected):
            raise ValueError(f"a {self.kind} experiment needs a {expected.__name__} excitation")
        if self.kind == "open_circuit" and self.load_ohm is not None:
            raise ValueError("an open_circuit experiment has load_ohm = None")
        if self.kind == "offline_generator":
            if self.drive_speed_rad_s is None or self.load_ohm is None:
                raise ValueError("an offline_generator experiment needs drive_speed_rad_s and load_ohm")
        elif self.drive_speed_rad_s is not None:
            raise ValueError("drive_speed_rad_s is only for offline_generator experiments")
        if self.kind not in ("open_circuit", "offline_generator") and self.load_ohm is None:
            raise ValueError(f"a {self.kind} experiment needs load_ohm (use kind='open_circuit' for none)")

    @property
    def period_s(self) -> float | None:
        return self.excitation.period_s
