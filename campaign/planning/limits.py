"""Rig limits against a run: its excitation (known exactly) and the model's predicted peaks.

Each check names the quantity, the limit's field in the campaign file and how to show it
to an engineer (bar, mm); values stay SI inside.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from campaign.planning.predict import Prediction
from campaign.planning.runs import Run
from daq.hal import RigLimits
from daq.plausibility import unit_slip
from model.vocabulary import shown, unit_of


@dataclass(frozen=True)
class Violation:
    run_id: str
    quantity: str
    predicted: float
    """SI."""
    limit: float
    """SI."""
    limit_field: str
    """The limit's name in the campaign file, e.g. ``limits.pressure_max_pa``."""

    @property
    def unit(self) -> str:
        """SI unit of predicted and limit (the limit field's name ends in it)."""
        return unit_of(self.limit_field).si

    def shown(self, value: float) -> str:
        """An SI value of this quantity as an engineer reads it: ``231.4 bar``."""
        return shown(self.limit_field, value, digits=4)

    def as_dict(self) -> dict[str, str | float]:
        keys = ("run_id", "quantity", "predicted", "limit", "unit", "limit_field")
        return {key: getattr(self, key) for key in keys}

    def __str__(self) -> str:
        slip = unit_slip(self.predicted, self.unit, 0.0, self.limit) if self.unit == "m" else ""
        return (
            f"{self.run_id}: {self.quantity} {self.shown(self.predicted)} "
            f"exceeds the limit {self.shown(self.limit)} ({self.limit_field}){slip}"
        )


@dataclass(frozen=True)
class Check:
    quantity: str
    limit_field: str
    """Its RigLimits field; the name's unit is how a violation is shown (model/vocabulary.py)."""
    value: Callable[[Run, Prediction | None], float | None]
    """The run's value of the quantity, SI; None where it does not apply."""
    predicted: bool = True
    """Whether the value comes from the model's prediction (False: from the excitation)."""


def _excitation_peak_velocity(run: Run, _: Prediction | None) -> float | None:
    c = run.conditions
    if c.frequency_hz is None or c.amplitude_m is None:
        return None
    return 2.0 * math.pi * c.frequency_hz * c.amplitude_m


def _predicted(
    peak: Callable[[Prediction], float | None],
) -> Callable[[Run, Prediction | None], float | None]:
    """A check's value from the prediction; None without one (find_violations skips those)."""
    return lambda _, prediction: None if prediction is None else peak(prediction)


CHECKS = (
    Check("excitation amplitude", "displacement_max_m", lambda run, _: run.conditions.amplitude_m, predicted=False),
    Check("excitation peak velocity", "velocity_max_m_s", _excitation_peak_velocity, predicted=False),
    Check("predicted peak pressure", "pressure_max_pa", _predicted(lambda p: p.peak_pressure_pa)),
    Check("predicted peak motor speed", "motor_speed_max_rad_s", _predicted(lambda p: p.peak_speed_rad_s)),
    Check("predicted peak generator speed", "generator_speed_max_rad_s", _predicted(lambda p: p.peak_speed_rad_s)),
    Check("predicted peak current", "current_max_a", _predicted(lambda p: p.peak_current_a)),
)


def find_violations(run: Run, prediction: Prediction | None, limits: RigLimits) -> list[Violation]:
    """Every limit the run would break; empty if it is safe to run. Without a prediction,
    only the excitation's own limits (amplitude, velocity) are checked: a run that breaks
    them is refused before the model is asked, which could not simulate it anyway."""
    violations = []
    for check in CHECKS:
        if check.predicted and prediction is None:
            continue
        value = check.value(run, prediction)
        limit = getattr(limits, check.limit_field)
        if value is not None and value > limit:
            violations.append(Violation(
                run.run_id,
                check.quantity,
                value,
                limit,
                f"limits.{check.limit_field}",
            ))
    return violations
