"""Model-form intervals: every estimate again under each plausible reading of what the
archive does not determine, and its statistical interval widened by the spread.

The statistical interval (statistics.ci95) covers the noise and the scatter between runs.
It cannot cover a value every run shares that the fits take as given, or a reading the
archive holds only as a bound. Two such are known:

- **the tank pressure** P_r (return_gauge_pa) where no reading at rest determines it: it
  enters T_m (Eq 24) as a constant torque (C_v without an intercept, the Coulomb
  evidence), and the model the leakage fit simulates (Eqs 18-19). It is read at each end
  of its bracket (return_pressure.py), or of OPEN_RANGES where nothing brackets it.
- **a transducer on its rail** (below -1 bar gauge, the line sucked to vacuum while the
  shaft coasts): the value is only known to lie at or beyond the rail, and the zero-phase
  filter spreads it over RAIL_REACH_PERIODS cut-off periods. Read as recorded (the rail)
  and not read at all: those samples left out of the shaft's balance (Eqs 26, 33-38).

`ci95_model_form` = [lo - max(0, value - min re-estimate), hi + max(0, max re-estimate -
value)] with [lo, hi] the statistical interval, cut to the parameter's range; where the
archive determines everything, it is the statistical interval.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from model.identification.estimate import Bounds, Estimate
from model.identification.records import RunRecord

RETURN = "return_gauge_pa"
OPEN_RANGES: Mapping[str, tuple[float, float]] = {RETURN: (0.0, 3.0e5)}
"""The plausible values of what the archive may leave open (daq/sim/variants.py draws rigs
from the same ranges): the tank pressure from an open tank (0 gauge, Fig 1) to a boosted
reservoir at 3 bar."""


@dataclass(frozen=True)
class Reading:
    """One plausible reading: a sentence naming it, the records as read, and the tank
    pressure taken as given (None: as the runs determine or bracket it)."""

    name: str
    records: Sequence[RunRecord]
    return_gauge_pa: float | None = None


def plausible_readings(records: Sequence[RunRecord], p_r_bracket: tuple[float, float] | None) -> list[Reading]:
    """Every reading of what these runs do not determine, besides the one identify took;
    p_r_bracket: the tank pressure's plausible range where the runs do not determine it."""
    readings = []
    if p_r_bracket is not None:
        readings += [Reading(f"{RETURN} = {value:.6g} Pa", records, value) for value in p_r_bracket]
    if any(r.unread is not None for r in records):
        readings.append(Reading("rail readings left out", [_without_unread(r) for r in records]))
    return readings


def _without_unread(record: RunRecord) -> RunRecord:
    if record.unread is None:
        return record
    return replace(record, dynamic=record.dynamic & ~record.unread, balance_mask=~record.unread)


def model_form_intervals(
    estimates: Mapping[str, Estimate], readings: Sequence[Reading],
    re_estimate: Callable[[Reading], Mapping[str, Estimate]], bounds: Bounds,
) -> dict[str, tuple[float, float]]:
    """Each estimate's statistical interval widened by the spread of its re-estimates
    under the readings (a reading that cannot re-estimate a value leaves it as it is)."""
    values: dict[str, list[float]] = {name: [e.value] for name, e in estimates.items()}
    for reading in readings:
        for name, e in re_estimate(reading).items():
            if name in values:
                values[name].append(e.value)
    out = {}
    for name, e in estimates.items():
        lo = e.ci95[0] - max(0.0, e.value - min(values[name]))
        hi = e.ci95[1] + max(0.0, max(values[name]) - e.value)
        low, high = bounds.get(name, (-float("inf"), float("inf")))
        out[name] = (max(lo, low), min(hi, high))
    return out
