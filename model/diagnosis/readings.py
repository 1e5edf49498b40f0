"""Which build readings the training runs chose, and whether the held-out runs tell them apart.

A rig is built to one reading of each printed equation the paper leaves ambiguous
(model/mechanisms.py's ``BUILD_READINGS``: the hose loss of Eq 23 on the motor's flow or on
the chambers' delivery; the motor node of Eq 16 with or without the accumulator's liquid;
Boes' law of Eq 44 on absolute or gauge pressure).
The reference calibration (selection.calibrated_reference) keeps the readings of its
lowest-cost fit, and fits each reading's other value too where none of its fits had it. A
reading is a cause too: "the motor node includes the accumulator's liquid" is something the
nominal model may get wrong. So for each reading the diagnosis reports the value chosen, the
best fit with the other value, and the held-out comparison of the two (significance.py's two
tests, the chosen against the other):

- *determined*: the held-out runs prefer the chosen reading beyond the noise and beyond the
  model's discrepancy over strokes (p below ``ALPHA`` and ``ALPHA_UNITS``, one test);
- otherwise the runs do not tell the two apart, or prefer the other, and the summary says
  "not determined by these runs": on the project's null variants the wrong node-volume
  reading often absorbs a variant's other departures better, on training and held-out runs
  alike (docs/diagnosis.md, "Each build reading against its other value").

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
    "boes_on_gauge": {0.0: "Boes' law (Eq 44) on absolute pressure", 1.0: "Boes' law (Eq 44) on gauge pressure"},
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
        train = self.other_training_cost / self.training_cost - 1.0
        said = (f"The reference has {READING_MEANINGS[self.name][self.chosen]} ({self.name} = {self.chosen:g}): "
                f"against the other reading's fit it costs {abs(train):.1%} {'less' if train >= 0 else 'more'} on the "
                f"training runs and {abs(self.removed):.0%} {'less' if self.removed >= 0 else 'more'} held out")
        if self.determined:
            return f"{said}, beyond the noise and the discrepancy over strokes: determined by these runs."
        return (f"{said} (z = {self.comparison.z:.1f}, paired t over {self.comparison.units} strokes = "
                f"{self.comparison.t_units:.1f}): not determined by these runs.")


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
