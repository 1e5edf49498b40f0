"""From a campaign to an ordered plan: runs, the manual steps between them, predictions.

Expansion turns every block into runs (one per condition and repetition). A condition two
blocks both ask for is run once, with both block names, recording the longer of the two
durations. Ordering minimises manual work: the hydraulic runs come first, grouped by
accumulator (an accumulator change is a manual step), then the offline-generator runs
(re-coupling the generator to the drive motor is a manual step). Each group opens with
its manual step; within a group runs keep the order of the campaign file.

``build_plan`` adds the model's predictions and the runs that would break a rig limit;
``check_plan`` refuses such a plan with every offending run, before anything moves.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass, replace
from typing import Any

from campaign.planning.limits import Violation, find_violations
from campaign.planning.predict import Prediction
from campaign.planning.runs import (
    RUN_ID_PREFIX,
    Conditions,
    Entry,
    ManualStep,
    Run,
    RunKind,
    known,
)
from campaign.planning.spec import (
    Block,
    Campaign,
    OfflineGeneratorBlock,
    OpenCircuitBlock,
    SweepBlock,
)


@dataclass(frozen=True)
class Group:
    """A manual step and the runs it prepares the rig for."""

    step: ManualStep
    runs: tuple[Run, ...]


@dataclass(frozen=True)
class Plan:
    campaign: Campaign
    groups: tuple[Group, ...]
    predictions: dict[str, Prediction]
    """By run_id; empty for a plan that was only expanded."""
    violations: tuple[Violation, ...] = ()

    @property
    def runs(self) -> tuple[Run, ...]:
        return tuple(run for group in self.groups for run in group.runs)

    @property
    def manual_steps(self) -> tuple[ManualStep, ...]:
        return tuple(group.step for group in self.groups)

    @property
    def entries(self) -> tuple[Entry, ...]:
        """Everything in the order the executor does it: each step, then its runs."""
        return remaining_entries(self.groups, ())

    @property
    def run_time_s(self) -> float:
        return sum(run.duration_s for run in self.runs)

    @property
    def manual_time_s(self) -> float:
        return len(self.groups) * self.campaign.manual_step_s

    @property
    def duration_s(self) -> float:
        return self.run_time_s + self.manual_time_s

    def run(self, run_id: str) -> Run:
        return next(run for run in self.runs if run.run_id == run_id)

    def remaining(self, complete: Collection[str]) -> tuple[Entry, ...]:
        """What is left once the runs in `complete` are done: a step only if a run needs it."""
        return remaining_entries(self.groups, complete)

    def as_json(self) -> dict[str, Any]:
        """The plan as `regen plan --json` writes it and the archive keeps it (SI, unit-named keys)."""
        return {
            "campaign": self.campaign.name,
            "description": self.campaign.description,
            "runs": [self._run_json(run) for run in self.runs],
            "manual_steps": [_step_json(group) for group in self.groups],
            "violations": [v.as_dict() for v in self.violations],
            "totals": {
                "runs": len(self.runs),
                "manual_steps": len(self.groups),
                "run_time_s": self.run_time_s,
                "manual_time_s": self.manual_time_s,
                "duration_s": self.duration_s,
            },
        }

    def _run_json(self, run: Run) -> dict[str, Any]:
        prediction = self.predictions.get(run.run_id)
        return {
            "run_id": run.run_id,
            "kind": run.kind,
            **run.conditions.as_dict(),
            "repetition": run.repetition,
            "rest_s": run.rest_s,
            "settle_s": run.settle_s,
            "record_s": run.record_s,
            "duration_s": run.duration_s,
            "blocks": list(run.blocks),
            **({"predicted": prediction.as_dict()} if prediction else {}),
        }


class PlanError(ValueError):
    """Runs the model predicts would break a rig limit; lists every one of them."""

    def __init__(self, violations: tuple[Violation, ...]) -> None:
        self.violations = violations
        runs = len({v.run_id for v in violations})
        lines = "\n".join(f"  {v}" for v in violations)
        super().__init__(
            f"refused: {runs} run(s) predicted to exceed a rig limit\n{lines}\n"
            "  fix: lower the excitation or change the load, or remove these runs"
        )


def _step_json(group: Group) -> dict[str, Any]:
    return {**group.step.__dict__, "before_run_id": group.runs[0].run_id}


def remaining_entries(groups: tuple[Group, ...], complete: Collection[str]) -> tuple[Entry, ...]:
    entries: list[Entry] = []
    for group in groups:
        runs = [run for run in group.runs if run.run_id not in complete]
        if runs:
            entries += [group.step, *runs]
    return tuple(entries)


def expand(campaign: Campaign) -> Plan:
    """The ordered plan without predictions."""
    return Plan(
        campaign=campaign,
        groups=_group(_merge(run for block in campaign.blocks for run in _block_runs(block))),
        predictions={},
    )


def build_plan(campaign: Campaign, predict: Callable[[Run], Prediction]) -> Plan:
    """The ordered plan with a prediction for every run and every predicted limit violation.

    `predict` is usually ``campaign.planning.predict.Predictor(params)``; it caches identical conditions.
    """
    plan = expand(campaign)
    violations = {run.run_id: find_violations(run, None, campaign.limits) for run in plan.runs}
    predictions = {run.run_id: predict(run) for run in plan.runs if not violations[run.run_id]}
    for run_id, prediction in predictions.items():
        violations[run_id] = find_violations(plan.run(run_id), prediction, campaign.limits)
    return replace(plan, predictions=predictions, violations=tuple(v for vs in violations.values() for v in vs))


def check_plan(plan: Plan) -> Plan:
    """The plan itself, or PlanError if any run is predicted to exceed a rig limit."""
    if plan.violations:
        raise PlanError(plan.violations)
    return plan


def run_id(kind: RunKind, conditions: Conditions, repetition: int) -> str:
    """Readable and stable: ``sweep-1hz-25mm-20ohm-0.32l-r1``, ``offline-300rpm-20ohm-r1``."""
    c = conditions
    parts = [
        f"{c.frequency_hz:g}hz" if c.frequency_hz is not None else "",
        f"{c.amplitude_m * 1e3:g}mm" if c.amplitude_m is not None else "",
        f"{c.drive_speed_rpm:g}rpm" if c.drive_speed_rpm is not None else "",
        f"{c.load_ohm:g}ohm" if c.load_ohm is not None else "",
        f"{c.accumulator_l:g}l" if c.accumulator_l is not None else "",
    ]
    return "-".join([RUN_ID_PREFIX[kind], *filter(None, parts), f"r{repetition}"])


def _block_conditions(block: Block) -> Iterator[tuple[Conditions, float | None]]:
    """Every condition of a block, with its excitation frequency (None offline)."""
    match block:
        case SweepBlock():
            for litres in block.accumulator_l:
                for e in block.excitations:
                    for ohm in block.load_ohm:
                        yield Conditions(e.frequency_hz, e.amplitude_m, ohm, litres), e.frequency_hz
        case OpenCircuitBlock():
            for litres in block.accumulator_l:
                for e in block.excitations:
                    yield Conditions(e.frequency_hz, e.amplitude_m, accumulator_l=litres), e.frequency_hz
        case OfflineGeneratorBlock():
            for ohm in block.load_ohm:
                for rpm in block.drive_speed_rpm:
                    yield Conditions(load_ohm=ohm, drive_speed_rpm=rpm), None


def _block_runs(block: Block) -> Iterator[Run]:
    timing = block.timing
    for conditions, frequency_hz in _block_conditions(block):
        for repetition in range(1, timing.repetitions + 1):
            yield Run(
                run_id=run_id(block.kind, conditions, repetition),
                kind=block.kind,
                conditions=conditions,
                repetition=repetition,
                settle_s=timing.settle.seconds(frequency_hz),
                record_s=timing.record.seconds(frequency_hz),
                blocks=(block.name,),
                rest_s=timing.rest_s,
            )


def _merge(runs: Iterator[Run]) -> list[Run]:
    """One run per run_id, in order of first appearance; the longer durations, all blocks."""
    merged: dict[str, Run] = {}
    for run in runs:
        first = merged.get(run.run_id)
        merged[run.run_id] = run if first is None else replace(
            first,
            rest_s=max(first.rest_s, run.rest_s),
            settle_s=max(first.settle_s, run.settle_s),
            record_s=max(first.record_s, run.record_s),
            blocks=(*first.blocks, *run.blocks),
        )
    return list(merged.values())


def _group(runs: list[Run]) -> tuple[Group, ...]:
    hydraulic = [run for run in runs if not run.is_offline]
    groups = [
        Group(_fit_accumulator(litres), tuple(run for run in hydraulic if run.conditions.accumulator_l == litres))
        for litres in sorted({known(run.conditions.accumulator_l, "accumulator_l") for run in hydraulic})
    ]
    offline = tuple(run for run in runs if run.is_offline)
    return tuple(groups + ([Group(OFFLINE_SETUP, offline)] if offline else []))


def _fit_accumulator(litres: float) -> ManualStep:
    return ManualStep(
        step_id=f"fit-{litres:g}l",
        action="fit_accumulator",
        label=f"fit the {litres:g} L accumulator",
        instruction=(
            f"Fit the {litres:g} L accumulator, check its gas pre-charge, bleed the air; "
            "generator coupled to the hydraulic motor"
        ),
        accumulator_l=litres,
    )


OFFLINE_SETUP = ManualStep(
    step_id="offline-setup",
    action="offline_setup",
    label="generator onto the drive motor",
    instruction=(
        "Offline set-up (Fig. 7): uncouple the generator from the hydraulic motor "
        "and couple it to the electric drive motor"
    ),
)
