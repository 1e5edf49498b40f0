"""What every fit returns: estimates under the parameter file's names, with 95 % CIs,
the runs they came from, and the data that draw the fit's figure.

Every estimate respects its parameter's physical range (the parameter set's min and max):
the fits solve bounded least-squares problems, and an optimum on a bound is reported at
the bound (at_bound "lower" or "upper") with the interval the data give, cut to the range,
and a sentence saying what that means."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

Bounds = Mapping[str, tuple[float, float]]
"""Parameter-file name -> (min, max), the physical range an estimate must stay in."""


class IdentificationError(ValueError):
    """The runs given cannot identify a parameter; the message says which runs to add."""


@dataclass(frozen=True)
class Estimate:
    """One identified value, in the unit of its parameter-file name.

    at_bound: "" inside the range, "lower" or "upper" when the bounded optimum sits on
    the parameter's min or max; note: one sentence on it (empty otherwise)."""

    value: float
    ci95: tuple[float, float]
    unit: str
    at_bound: str = ""
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"value": self.value, "ci95": list(self.ci95), "unit": self.unit,
                               "at_bound": bool(self.at_bound)}
        if self.at_bound:
            doc["bound"] = self.at_bound
            doc["note"] = self.note
        return doc

    @property
    def half_width(self) -> float:
        return (self.ci95[1] - self.ci95[0]) / 2.0


def bounded_estimate(name: str, value: float, ci95: tuple[float, float], unit: str, bounds: Bounds) -> Estimate:
    """The estimate with its value and interval kept inside name's range, marked where
    the optimum sits on a bound (within 1e-9 of the range)."""
    lo, hi = bounds.get(name, (-math.inf, math.inf))
    tol = 1e-9 * max(abs(lo) if math.isfinite(lo) else 0.0, abs(hi) if math.isfinite(hi) else 0.0, 1e-30)
    v = min(max(value, lo), hi)
    interval = (min(max(ci95[0], lo), hi), min(max(ci95[1], lo), hi))
    side = "lower" if v <= lo + tol else "upper" if v >= hi - tol else ""
    if not side:
        return Estimate(v, interval, unit)
    bound = lo if side == "lower" else hi
    note = (f"{name} sits on its {side} bound {bound:g} {unit}: the data put the optimum at or beyond the "
            f"physical range, and its 95 % interval [{interval[0]:.4g}, {interval[1]:.4g}] is what the range leaves")
    return Estimate(v, interval, unit, side, note)


@dataclass(frozen=True)
class Fit:
    """The result of one fit_<what>_<method> function.

    estimates: parameter-file name -> Estimate; runs_used: run ids whose samples entered;
    figure: arrays and numbers that draw the paper's figure for this fit (axes, fitted
    line, error surface), named with units; evidence: terms fitted beside the paper's
    parameters so that a listed cause (a Coulomb torque, a rectifier drop) does not bias
    them, each an Estimate under the parameter file's name of that cause.
    """

    method: str
    estimates: Mapping[str, Estimate]
    runs_used: tuple[str, ...]
    figure: Mapping[str, Any] = field(default_factory=dict, repr=False)
    evidence: Mapping[str, Estimate] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    def value(self, name: str) -> float:
        return self.estimates[name].value
