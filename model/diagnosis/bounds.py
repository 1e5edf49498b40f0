"""A fitted value on its bound is a finding about the model's structure.

A calibrated or fitted value that ends within ``AT_BOUND_FRACTION`` of its span from a
bound (``FitOutcome.bounds``: the paper's parameters within their ``CALIBRATION_SPANS``
around the identified value, the open values within ``OPEN_VALUES``, a mechanism's own
within its bounds; model/mechanisms.py) is one the training runs push against the model's
space. What the data want there is the sign of the trajectory cost's slope in that value
(``FitOutcome.gradient``, 2 J^T r of the fit's Jacobian and residuals): a slope that would
carry it further out means the model, as built, cannot do what the runs show through that
value (the closed valves leak more than the model allows, or something else passes flow
there); a slope pointing back inside means the bound does not bind. A bound that is one of
the readings a rig is built to (``OPEN_READINGS``: the switch-on one-sided, at 0, or centred,
at 0.5) is a reading chosen, not a shortfall of the model, and is said so.
"""

from __future__ import annotations

from dataclasses import dataclass

from model.diagnosis.fitting import FitOutcome
from model.mechanisms import OPEN_READINGS
from model.parameters import ParameterSet

AT_BOUND_FRACTION = 0.01
"""A value within this share of its span from a bound is on it."""

STRUCTURE: dict[tuple[str, str], str] = {
    ("k_t", "lower"): ("the generator takes less torque per ampere than identified, or the rotor loses a torque the "
                       "model does not have (a friction, a back pressure at the motor's outlet) and k_T stands in for it"),
    ("k_t", "upper"): "the generator takes more torque per ampere than identified, or the rotor carries a load the model lacks",
    ("k_v", "lower"): ("the generator's EMF is below the identified constant, or the circuit loses a voltage the model "
                       "does not have (a rectifier's forward drop) and k_V stands in for it"),
    ("k_v", "upper"): "the generator's EMF is above the identified constant, or the circuit gains a voltage the model lacks",
    ("r_in_ohm", "lower"): ("the circuit drops less voltage with current than its identified resistance, or the drop is "
                            "not ohmic (a rectifier's forward drop is constant in the current)"),
    ("r_in_ohm", "upper"): "the circuit drops more voltage with current than its identified resistance allows",
    ("c_v_nm_s_rad", "lower"): "the shaft loses less torque with speed than identified, or its loss follows another law",
    ("c_v_nm_s_rad", "upper"): ("the shaft loses more torque with speed than identified, or a loss of another law "
                                "(a Coulomb torque, a windage) stands in for it"),
    ("eta_v_nominal", "lower"): "the motor leaks more than identified, or the leakage follows another law",
    ("eta_v_nominal", "upper"): "the motor leaks less than identified, or flow is lost elsewhere than in the motor",
    ("j_t_kg_m2", "lower"): "the shaft follows the torque faster than its smallest inertia allows",
    ("j_t_kg_m2", "upper"): ("the shaft lags the torque more than its largest inertia allows: a compliance or a delay "
                             "the model does not have"),
    ("p_cv_refill_pa", "lower"): ("the refilling chamber sits higher than the tank with no preload at all: the tank "
                                  "pressure is above the model's, or something lifts the refilling side"),
    ("p_cv_refill_pa", "upper"): ("the refilling chamber sits lower than the largest preload allows: the tank pressure is "
                                  "below the model's, or the refill path loses more than its valve"),
    ("valve_leak_m3_s_pa", "lower"): ("the chambers hold their pressure better than leak-free valves allow: a compliance "
                                      "or a flow of the node is off"),
    ("valve_leak_m3_s_pa", "upper"): ("the closed valves leak more than the model allows, or something else passes flow "
                                      "there"),
    ("precharge_band_pa", "lower"): "the accumulator switches on more sharply than the narrowest band allows",
    ("precharge_band_pa", "upper"): ("the accumulator switches on more gradually than the widest band allows: its gas "
                                     "law or its pre-charge is another"),
    ("precharge_band_below", "lower"): "the accumulator switches on above its pre-charge: the pre-charge is higher",
    ("precharge_band_below", "upper"): "the accumulator switches on further below its pre-charge than allowed: it is lower",
}


@dataclass(frozen=True)
class BoundHit:
    name: str
    side: str
    """"lower" or "upper"."""
    bound: float
    value: float
    cost_gradient: float
    """d(training cost)/d(value) at the end, per SI unit of the value."""

    @property
    def presses(self) -> bool:
        """Whether the data want the value beyond the bound (the cost falls that way)."""
        return self.cost_gradient > 0 if self.side == "lower" else self.cost_gradient < 0

    @property
    def is_reading(self) -> bool:
        """Whether the bound is one of the readings a rig is built to (``OPEN_READINGS``)."""
        return self.bound in OPEN_READINGS.get(self.name, ())

    def sentence(self, unit: str) -> str:
        way = "below" if self.side == "lower" else "above"
        unit = "" if unit == "1" else f" {unit}"
        if self.is_reading:
            return f"{self.name} ends at {self.bound:.4g}{unit}, one of the readings a rig is built to"
        if not self.presses:
            return f"{self.name} ends at its {self.side} bound {self.bound:.4g}{unit}, but the data do not press it further"
        meaning = STRUCTURE.get((self.name, self.side),
                                f"the model needs {'less' if self.side == 'lower' else 'more'} of what {self.name} "
                                "does than its span allows, or another effect acts where it does")
        return f"the fit wants {self.name} {way} its {self.bound:.4g}{unit} bound: {meaning}"

    def to_json(self, unit: str) -> dict:
        return {"name": self.name, "side": self.side, "bound": self.bound, "value": self.value, "unit": unit,
                "cost_gradient_per_unit": self.cost_gradient, "data_want": self._want(), "reading": self.is_reading,
                "description": self.sentence(unit)}

    def _want(self) -> str:
        if not self.presses:
            return "inside"
        return "below the bound" if self.side == "lower" else "above the bound"


def bound_hits(outcome: FitOutcome) -> list[BoundHit]:
    """Every fitted value of the outcome within ``AT_BOUND_FRACTION`` of its span from a bound."""
    hits = []
    for name, (lower, upper) in outcome.bounds.items():
        value, margin = outcome.extension.values[name], AT_BOUND_FRACTION * (upper - lower)
        side = "lower" if value <= lower + margin else "upper" if value >= upper - margin else ""
        if side:
            hits.append(BoundHit(name, side, lower if side == "lower" else upper, value,
                                 outcome.gradient.get(name, 0.0)))
    return hits


def unit_of(name: str, nominal: ParameterSet) -> str:
    return nominal.parameters[name].unit if name in nominal else "s"


def bounds_json(outcome: FitOutcome, nominal: ParameterSet) -> list[dict]:
    return [h.to_json(unit_of(h.name, nominal)) for h in bound_hits(outcome)]


def bounds_sentence(outcome: FitOutcome, nominal: ParameterSet, label: str) -> str:
    """One sentence on the values the data press against their bounds, or ""."""
    pressed = [h for h in bound_hits(outcome) if h.presses and not h.is_reading]
    if not pressed:
        return ""
    return (f" {label} ends on {len(pressed)} bound(s) the data press against, evidence about the model's structure: "
            + "; ".join(h.sentence(unit_of(h.name, nominal)) for h in pressed) + ".")
