"""The feasible grid of a next campaign: candidate runs the rig can do, by the planning's
own pre-flight (limits.py against predict.py's peaks), so a campaign built from them
passes `regen plan`.

The grid spans the run kinds of a campaign file (sweep points with a load, open-circuit
runs, offline-generator runs), frequencies, amplitudes, loads and the accumulators on the
rig's shelf; each candidate runs as long as the base campaign's runs do (its first block of
the kind, or the defaults below), recording at least ``MIN_RECORD_CYCLES``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from campaign.planning.limits import find_violations
from campaign.planning.plan import run_id
from campaign.planning.predict import Predictor
from campaign.planning.runs import Conditions, Run
from campaign.planning.spec import Campaign, OfflineGeneratorBlock, Timing
from model.design.candidates import CandidateRun
from model.units import rad_s_to_rpm, rpm_to_rad_s


@dataclass(frozen=True)
class GridSpec:
    """The levels the grid is drawn from (SI; litres; None in loads = open circuit)."""

    frequencies_hz: tuple[float, ...] = (0.5, 1.0, 1.5)
    amplitudes_m: tuple[float, ...] = (0.015, 0.025)
    loads_ohm: tuple[float | None, ...] = (None, 11.0, 20.0, 40.0, 80.0)
    accumulators_l: tuple[float, ...] | None = None
    """None: every accumulator on the rig's shelf."""
    offline_rpm: tuple[float, ...] = ()
    offline_loads_ohm: tuple[float, ...] = (20.0,)


MIN_RECORD_CYCLES = 4
"""A candidate records at least this many cycles (eight strokes): the diagnosis judges two
models on held-out strokes (model/diagnosis/significance.py), and one 2 s run at 0.5 Hz has
two, too few for its paired test however far apart the rivals' predictions are (measured:
bench/propose_seeds.py seed 3, a Coulomb torque against a back pressure 9.1 noise units
apart on such a run, not told apart)."""
DEFAULT_HYDRAULIC = (0.5, 2.0, 2.0)
"""rest_s, settle_s, record_s of a hydraulic candidate when the base campaign has none."""
DEFAULT_OFFLINE = (0.5, 2.0)


def candidate_grid(base: Campaign, spec: GridSpec = GridSpec()) -> list[CandidateRun]:
    """Every combination of the spec's levels, timed as the base campaign's runs."""
    shelf = spec.accumulators_l or base.rig.accumulators_l
    out = []
    for litres in shelf:
        for f in spec.frequencies_hz:
            rest_s, settle_s, record_s = _hydraulic_timing(base, f)
            for a in spec.amplitudes_m:
                for load in spec.loads_ohm:
                    kind = "open_circuit" if load is None else "sweep"
                    out.append(CandidateRun(kind, litres, f, a, load, settle_s=settle_s, record_s=record_s,
                                            rest_s=rest_s))
    settle_s, record_s = _offline_timing(base)
    for rpm in spec.offline_rpm:
        for load in spec.offline_loads_ohm:
            out.append(CandidateRun("offline_generator", None, load_ohm=load, drive_speed_rad_s=rpm_to_rad_s(rpm),
                                    settle_s=settle_s, record_s=record_s))
    return out


def feasible(candidates: Sequence[CandidateRun], base: Campaign, predictor: Predictor) -> list[CandidateRun]:
    """The candidates no rig limit refuses: the excitation's own limits, then the
    planner's predicted peaks, as `regen plan` checks them."""
    out = []
    for c in candidates:
        run = planned_run(c)
        if find_violations(run, None, base.limits):
            continue
        if not find_violations(run, predictor(run), base.limits):
            out.append(c)
    return out


def planned_run(c: CandidateRun, block: str = "proposed") -> Run:
    """A candidate as the planner's Run."""
    rpm = None if c.drive_speed_rad_s is None else round(rad_s_to_rpm(c.drive_speed_rad_s), 6)
    conditions = Conditions(c.frequency_hz, c.amplitude_m, c.load_ohm,
                            None if c.kind == "offline_generator" else c.accumulator_l, rpm)
    return Run(run_id(c.kind, conditions, 1), c.kind, conditions, 1, c.settle_s, c.record_s, (block,),  # type: ignore[arg-type]
               rest_s=c.rest_s)


def _hydraulic_timing(base: Campaign, frequency_hz: float) -> tuple[float, float, float]:
    timing = _first_timing(base, hydraulic=True)
    rest_s, settle_s, record_s = DEFAULT_HYDRAULIC if timing is None else (
        timing.rest_s, timing.settle.seconds(frequency_hz), timing.record.seconds(frequency_hz))
    return rest_s, settle_s, max(record_s, MIN_RECORD_CYCLES / frequency_hz)


def _offline_timing(base: Campaign) -> tuple[float, float]:
    timing = _first_timing(base, hydraulic=False)
    return DEFAULT_OFFLINE if timing is None else (timing.settle.seconds(None), timing.record.seconds(None))


def _first_timing(base: Campaign, hydraulic: bool) -> Timing | None:
    blocks = [b for b in base.blocks if isinstance(b, OfflineGeneratorBlock) != hydraulic]
    return blocks[0].timing if blocks else None
