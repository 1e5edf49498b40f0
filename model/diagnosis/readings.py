"""Which build readings the training runs chose, and whether the held-out runs tell them apart.

A rig is built to one reading of each printed equation the paper leaves ambiguous
(model/mechanisms.py's ``BUILD_READINGS``: the hose loss of Eq 23 on the motor's flow or on
the chambers' delivery; the motor node of Eq 16 with or without the accumulator's liquid).
The reference calibration (selection.calibrated_reference) fits every combination of them
and keeps the one with the lowest training cost. A reading is a cause too: "the motor node
includes the accumulator's liquid" is something the nominal model may get wrong. So for
each reading the diagnosis reports the value chosen, the best fit with the other value, and
the held-out comparison of the two (significance.py's two tests, chosen against the other):

- *determined*: the held-out runs prefer the chosen reading beyond the noise and beyond the
  model's discrepancy over strokes (p below ``ALPHA`` and ``ALPHA_UNITS``, one test);
- otherwise the runs do not tell the two apart, and the summary says so: the choice then
  rests on a training cost a few per cent lower, where a misspecified corner can win by
  trading the calibrated values (on the project's null variants the rig's own reading,
  fitted in full, lost that way by 1-2 % of training cost: docs/diagnosis.md).

``removed`` is the share of the other reading's weighted held-out error the chosen one
removes (1 - E_chosen / E_other; negative when the held-out runs fit the other better).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from model.comparison.grid import PreparedRun
from model.diagnosis.fitting import FitOutcome
from model.diagnosis.significance import ALPHA, ALPHA_UNITS, Comparison, compare
from model.mechanisms import BUILD_READINGS

READING_MEANINGS = {
    "hose_loss_on_delivery": {0.0: "the hose loss of Eq 23 on the motor's flow Q_m",
                              1.0: "the hose loss of Eq 23 on the chambers' delivery Q_cout + Q_rout"},
    "node_includes_accumulator_liquid": {0.0: "the motor node of Eq 16 without the accumulator's liquid",
                                         1.0: "the motor node of Eq 16 with the accumulator's liquid"},
}
"""What each value of a build reading means, for the summary."""


@dataclass(frozen=True)
class ReadingChoice:
    """One build reading: the value chosen, the best fit with the other, and their held-out comparison."""

    name: str
    chosen: float
    other: float
    training_cost: float
    other_training_cost: float
    comparison: Comparison
    """The chosen reading's fit (B) against the other's (A) on the held-out runs."""

    @property
    def determined(self) -> bool:
        return self.comparison.p_noise < ALPHA and self.comparison.p_units < ALPHA_UNITS

    @property
    def removed(self) -> float:
        return self.comparison.relative_gain

    def to_json(self) -> dict:
        return {"name": self.name, "chosen": self.chosen, "other": self.other,
                "meaning": READING_MEANINGS[self.name][self.chosen],
                "training_cost": self.training_cost, "other_training_cost": self.other_training_cost,
                "held_out_error_removed": self.removed, "determined": self.determined,
                "z": self.comparison.z, "p_noise": self.comparison.p_noise, "t_units": self.comparison.t_units,
                "p_units": self.comparison.p_units, "units": self.comparison.units}

    def sentence(self) -> str:
        said = f"The runs chose {READING_MEANINGS[self.name][self.chosen]} ({self.name} = {self.chosen:g})"
        if self.determined:
            return f"{said}: it removes {self.removed:.0%} of the other reading's held-out error."
        if self.removed < 0:
            return (f"{said} on a training cost {self.other_training_cost / self.training_cost - 1:.1%} lower, but the "
                    f"held-out runs fit the other reading {-self.removed:.0%} better: not determined by these runs.")
        return (f"{said}, but the held-out runs do not tell it from the other reading ({self.removed:.0%} of its "
                f"error removed, z = {self.comparison.z:.1f}, paired t over {self.comparison.units} strokes "
                f"= {self.comparison.t_units:.1f}): not determined by these runs.")


def reading_choices(fits: Sequence[FitOutcome], chosen: FitOutcome,
                    held_out: Sequence[PreparedRun]) -> tuple[ReadingChoice, ...]:
    """For each build reading, the chosen fit against the lowest-cost fit with the other
    value (a reading no fit took the other value of is left out)."""
    out = []
    for name in BUILD_READINGS:
        value = chosen.extension.values[name]
        others = [f for f in fits if f.extension.values[name] != value]
        if not others:
            continue
        other = min(others, key=lambda f: f.training_cost)
        out.append(ReadingChoice(name, value, other.extension.values[name], chosen.training_cost,
                                 other.training_cost, compare(held_out, other.predictions, chosen.predictions)))
    return tuple(out)
