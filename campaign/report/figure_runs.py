"""Which runs each validation figure shows, chosen from the conditions as the paper chose:

- by excitation (Figs 11-12): for each excitation, the loaded sine run at the lowest load
  and the smallest accumulator (the paper: 11 ohm, 0.16 L);
- by load (Figs 13-15): the excitation and accumulator at which the most loads were run,
  one run per load (the paper: 1 Hz/25 mm at 11-40 ohm);
- by accumulator (Figs 16-17, 20): the excitation and load at which the most capacities
  were run, one run per capacity (the paper: 1 Hz/25 mm, 20 ohm, 0.16-0.75 L).

Ties go to the higher peak piston velocity (2 pi f S), then to the larger accumulator or
the lower load; of repeated runs the first run id is shown. A study needs two values of
what it varies, or it returns nothing and the report says why.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, TypeVar


class HasConditions(Protocol):
    @property
    def run_id(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def conditions(self) -> Mapping[str, Any]: ...


R = TypeVar("R", bound=HasConditions)


def loaded_sine(runs: Sequence[R]) -> list[R]:
    return sorted((r for r in runs if r.conditions.get("load_ohm") and r.conditions.get("frequency_hz")
                   and r.conditions.get("amplitude_m") and r.kind == "sine"), key=lambda r: r.run_id)


def by_excitation(runs: Sequence[R]) -> list[R]:
    chosen: dict[tuple, R] = {}
    for r in sorted(loaded_sine(runs), key=lambda r: (_c(r, "load_ohm"), _c(r, "accumulator_l"), r.run_id)):
        chosen.setdefault(excitation(r), r)
    return [chosen[key] for key in sorted(chosen)]


def by_load(runs: Sequence[R]) -> list[R]:
    return _study(runs, "load_ohm", lambda r: (*excitation(r), _c(r, "accumulator_l")),
                  tie=lambda key: (key[0] * key[1], key[2]))


def by_accumulator(runs: Sequence[R]) -> list[R]:
    return _study(runs, "accumulator_l", lambda r: (*excitation(r), _c(r, "load_ohm")),
                  tie=lambda key: (key[0] * key[1], -key[2]))


def excitation(r: HasConditions) -> tuple[float, float]:
    return _c(r, "frequency_hz"), _c(r, "amplitude_m")


def _study(runs: Sequence[R], varied: str, fixed: Callable[[R], tuple],
           tie: Callable[[tuple], tuple]) -> list[R]:
    """One run per value of `varied` in the group of equal `fixed` with the most values."""
    groups: dict[tuple, dict[float, R]] = {}
    for r in loaded_sine(runs):
        groups.setdefault(fixed(r), {}).setdefault(_c(r, varied), r)
    if not groups:
        return []
    key = max(groups, key=lambda k: (len(groups[k]), tie(k)))
    group = groups[key]
    return [group[v] for v in sorted(group)] if len(group) >= 2 else []


def _c(r: HasConditions, key: str) -> float:
    return float(r.conditions[key])
