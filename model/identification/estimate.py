"""What every fit returns: estimates under the parameter file's names, with 95 % CIs,
the runs they came from, and the data that draw the fit's figure."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


class IdentificationError(ValueError):
    """The runs given cannot identify a parameter; the message says which runs to add."""


@dataclass(frozen=True)
class Estimate:
    """One identified value, in the unit of its parameter-file name."""

    value: float
    ci95: tuple[float, float]
    unit: str

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "ci95": list(self.ci95), "unit": self.unit}


@dataclass(frozen=True)
class Fit:
    """The result of one fit_<what>_<method> function.

    estimates: parameter-file name -> Estimate; runs_used: run ids whose samples entered;
    figure: arrays and numbers that draw the paper's figure for this fit (axes, fitted
    line, error surface), named with units.
    """

    method: str
    estimates: Mapping[str, Estimate]
    runs_used: tuple[str, ...]
    figure: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    def value(self, name: str) -> float:
        return self.estimates[name].value
