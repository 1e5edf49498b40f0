"""Ranking candidates and forward selection of causes.

The reference of round 1 is the nominal model calibrated on the training runs
(model/mechanisms.py's ``CALIBRATED``: C_v, k_T, k_V, R_in, eta_v and the open values
re-fitted, the build readings chosen), from the nominal values and from the corners of the
open readings that cost least (``calibrated_reference``), then polished from the best
candidate's (``polished``). Round 1 fits every mechanism of the library alone on the
training runs (in parallel, through an executor), with every calibrated value re-fitted
again from the reference's, and compares each with the reference on the held-out runs
(model/diagnosis/significance.py). Candidates are ranked by how much they cut the
weighted held-out error. The first in rank that is significant (beats the noise,
Bonferroni over the round's candidates, and is relevant) and not contradicted by its
balance (model/diagnosis/evidence.py: its balance, with it fitted, keeps a term no
mechanism has, or closes worse than before it; for the tank pressure, the refilling
chamber's pressure moves away from the measurement) is accepted. Each further round fits every
remaining mechanism together with those accepted (all parameters free, starting from the
accepted values) and compares with the model of the previous round re-calibrated (its
mechanisms and every calibrated nominal parameter re-fitted jointly), so a second cause is
accepted only if it adds significantly to the first; each remaining mechanism starts there
from the values its own round-1 fit found (the valley its starts searched). Mechanisms declared confounded with
an accepted one are not fitted on top of it: they are its alternatives, not a second
cause. Selection stops when a round accepts nothing or after ``max_causes``.

Every fit carries the priors of what identification determined (``SelectionInputs.priors``,
model/diagnosis/priors.py), and a candidate whose parameter identification reported as
evidence (``SelectionInputs.starts``: a rectifier drop, a Coulomb torque) starts there.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from model.comparison.grid import PreparedRun
from model.comparison.measured_run import MeasuredRun
from model.diagnosis.evidence import BalanceEvidence, balance_evidence, contradiction, refill_contradiction
from model.diagnosis.fitting import FitOutcome, FitTask, Jacobian, fit
from model.diagnosis.readings import ReadingChoice, reading_choices
from model.diagnosis.significance import Comparison, compare
from model.executor import Executor
from model.mechanisms import (
    BUILD_READINGS,
    CALIBRATED,
    MECHANISM_BY_ID,
    OPEN_READINGS,
    REFILL,
    REFITTED,
    Extension,
    confounded_with,
    reading_corners,
)
from model.parameters import ParameterSet

DEFAULT_MAX_CAUSES = 2
REFERENCE_CORNERS = 2
"""Corners of the open readings the reference is fitted from besides the nominal values."""
REFERENCE_FITS = 1 + len(reading_corners()) + REFERENCE_CORNERS + len(BUILD_READINGS)
"""Model fits and evaluations the reference of round 1 takes at most (counted by the progress bar)."""


@dataclass(frozen=True)
class Candidate:
    added: str
    outcome: FitOutcome
    comparison: Comparison
    """Against the round's reference model, on the held-out runs."""
    significant: bool
    contradiction: str | None = None
    checked: bool = False
    """Whether its balance was examined (only significant candidates up to the accepted one)."""


@dataclass(frozen=True)
class Round:
    number: int
    reference: FitOutcome
    candidates: tuple[Candidate, ...]
    """Ranked, best first."""
    accepted: Candidate | None


@dataclass(frozen=True)
class SelectionInputs:
    nominal: ParameterSet
    train: tuple[PreparedRun, ...]
    held_out: tuple[PreparedRun, ...]
    train_measured: tuple[MeasuredRun, ...]
    mechanisms: tuple[str, ...]
    max_causes: int = DEFAULT_MAX_CAUSES
    jacobian: Jacobian = Jacobian.SENSITIVITIES
    phases_s: dict[str, float] = field(default_factory=dict, compare=False)
    """Wall time of each phase (s), filled in as the selection runs: reference, round_1, ..."""
    priors: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """name -> (mean, standard deviation), SI: identification's values, held by a penalty."""
    starts: Mapping[str, float] = field(default_factory=dict)
    """A mechanism parameter -> the value identification reported as evidence: its fit starts there."""

    @property
    def every_run(self) -> tuple[PreparedRun, ...]:
        return self.train + self.held_out


@dataclass(frozen=True)
class Selection:
    baseline: FitOutcome
    """The reference (calibrated nominal) model of round 1."""
    rounds: list[Round]
    final: FitOutcome
    """The accepted mechanisms with every calibrated parameter re-fitted."""
    readings: tuple[ReadingChoice, ...]
    """The build readings the reference chose, each against its other value (readings.py)."""


def forward_selection(inputs: SelectionInputs, executor: Executor) -> Selection:
    """The reference model, every round of the selection, the final model and the readings."""
    clock = _PhaseClock(inputs.phases_s)
    baseline, readings = calibrated_reference(inputs, executor)
    clock.lap("reference")
    first = executor.map(fit, [_task(inputs, (m,), baseline) for m in inputs.mechanisms])
    alone = {m: _own_values(m, o) for m, o in zip(inputs.mechanisms, first)}
    baseline = polished(inputs, baseline, first, executor)
    rounds = [_round(1, inputs, baseline, inputs.mechanisms, first)]
    clock.lap("round_1")
    while True:
        accepted = rounds[-1].accepted
        if accepted is None:
            return Selection(baseline, rounds, rounds[-1].reference, readings)
        reference = recalibrated(inputs, accepted.outcome, executor)
        clock.lap(f"recalibration_{len(rounds)}")
        pool = _pool(inputs.mechanisms, reference.extension.mechanisms)
        if not pool or len(rounds) >= inputs.max_causes:
            return Selection(baseline, rounds, reference, readings)
        outcomes = executor.map(fit, [_task(inputs, (*reference.extension.mechanisms, m), reference, alone[m])
                                      for m in pool])
        reference = polished(inputs, reference, outcomes, executor)
        rounds.append(_round(len(rounds) + 1, inputs, reference, pool, outcomes))
        clock.lap(f"round_{len(rounds)}")


class _PhaseClock:
    """Wall time (s) since the last lap, into phases_s under each lap's name."""

    def __init__(self, phases_s: dict[str, float]):
        self.phases_s, self._last = phases_s, time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.phases_s[name] = now - self._last
        self._last = now


def calibrated_reference(inputs: SelectionInputs, executor: Executor) -> tuple[FitOutcome, tuple[ReadingChoice, ...]]:
    """The nominal model calibrated on the training runs, and its build readings each
    against the other value: ``REFITTED`` fitted with the nominal set's build readings,
    then from the ``REFERENCE_CORNERS`` corners of ``OPEN_READINGS`` that cost least with
    that fit's other values (each corner evaluated, not fitted: 32 evaluations cost less
    than one fit), each fit holding its corner's build readings; the lowest training cost
    wins. A fit does not leave the valley of the readings it starts in (model/mechanisms.py's
    ``OPEN_READINGS``), and every candidate starts from the reference and holds its build
    readings, so a reference left in the wrong valley hands every candidate an error it can
    absorb.

    Then, for each build reading no fit so far took the other value of, the cheapest corner
    with that reading flipped (the winner's others kept) is fitted too, for readings.py's
    comparison. Such a fit becomes the reference only where it beats the winner on the
    training runs as a candidate must on the held-out ones (significance.py: beyond the
    noise, beyond the discrepancy over strokes, and relevantly; Bonferroni over the flips).
    Eligible on any lower cost, those fits lost 6 of the 140 listed causes of the
    found/missed table and let 14 of 160 null round-1 candidates pass the paired test alone,
    against 5 (docs/diagnosis.md, "The open readings' corners"); never eligible, a rig with
    Boes' law on gauge pressure kept the absolute reading at 2.6x the flip's training cost."""
    given = Extension((), {name: float(inputs.nominal[name]) for name in BUILD_READINGS})
    first, = executor.map(fit, [_refit_task(inputs, (), given)])
    corners = [Extension((), {**first.extension.values, **c}) for c in reading_corners()]
    costs = executor.map(fit, [FitTask((), inputs.nominal, inputs.train, (), c, (), inputs.jacobian) for c in corners])
    ranked = sorted(zip(costs, corners), key=lambda pair: pair[0].training_cost)
    refits = executor.map(fit, [_refit_task(inputs, (), c) for _, c in ranked[:REFERENCE_CORNERS]])
    fits = [first, *refits]
    chosen = min(fits, key=lambda o: o.training_cost)
    flipped = [_flipped(name, chosen, [c for _, c in ranked]) for name in BUILD_READINGS
               if all(f.extension.values[name] == chosen.extension.values[name] for f in fits)]
    others = executor.map(fit, [_refit_task(inputs, (), c) for c in flipped])
    reference = _decisive(inputs, chosen, others)
    return reference, reading_choices([*fits, *others], reference, inputs.held_out)


def _decisive(inputs: SelectionInputs, base: FitOutcome, flips: Sequence[FitOutcome]) -> FitOutcome:
    """The cheapest of the flipped readings' fits that beats base on the training runs as a
    candidate must on the held-out ones (Bonferroni over the flips), else base."""
    wins = [o for o in flips if compare(inputs.train, base.predictions, o.predictions).significant(len(flips))]
    return min(wins, key=lambda o: o.training_cost, default=base)


def _refit_task(inputs: SelectionInputs, mechanisms: tuple[str, ...], start: Extension) -> FitTask:
    """Fit these mechanisms with every ``REFITTED`` value free, from start, on the training
    runs (predicting every run), under identification's priors."""
    return FitTask(mechanisms, inputs.nominal, inputs.train, inputs.every_run, start, REFITTED,
                   jacobian=inputs.jacobian, priors=inputs.priors)


def _flipped(name: str, chosen: FitOutcome, ranked: Sequence[Extension]) -> Extension:
    """The cheapest corner with the chosen build readings but ``name``'s other value."""
    want = {n: chosen.extension.values[n] for n in BUILD_READINGS}
    want[name] = next(v for v in OPEN_READINGS[name] if v != want[name])
    return next(c for c in ranked if all(c.values[n] == want[n] for n in BUILD_READINGS))


def polished(inputs: SelectionInputs, reference: FitOutcome, outcomes: Sequence[FitOutcome],
             executor: Executor) -> FitOutcome:
    """The reference re-fitted from the calibrated values of the candidate with the lowest
    training cost, its own mechanism left out; kept if it fits the training runs better.
    Each candidate re-fits every calibrated value from the reference, with its own starts,
    so it may simply have converged further: without this, a null rig's tank pressure fitted
    at 1.06 bar (the rig's: 1.00) was claimed for what a better-converged calibration gives
    without it. The reference gets every chance its candidates had."""
    best = min(outcomes, key=lambda o: o.training_cost, default=None)
    if best is None or best.training_cost >= reference.training_cost:
        return reference
    mechanisms = reference.extension.mechanisms
    own = {p.name for m in mechanisms for p in MECHANISM_BY_ID[m].parameters}
    start = Extension(mechanisms, {k: v for k, v in best.extension.values.items() if k in CALIBRATED or k in own})
    refit, = executor.map(fit, [_refit_task(inputs, mechanisms, start)])
    return refit if refit.training_cost < reference.training_cost else reference


def recalibrated(inputs: SelectionInputs, accepted: FitOutcome, executor: Executor) -> FitOutcome:
    """The accepted model with every calibrated nominal parameter re-fitted jointly with its
    mechanisms: the next round's reference, with the freedom its candidates will have. Each
    build reading is then flipped once more, the flip kept where it beats the re-fit on the
    training runs as a candidate must held out (as in calibrated_reference): a reading the
    reference chose for a cause it lacked is given back. On the 20-seed table the reference
    took Boes' gauge reading for a pre-charge 4-8 bar low (the oil's softening below 20 bar
    stood in for the gas the model had switched off), and held, the final model with the
    pre-charge found was 1.9-2.2x the noise against 1.2-1.6x."""
    mechanisms = accepted.extension.mechanisms
    outcome, = executor.map(fit, [_refit_task(inputs, mechanisms, accepted.extension)])
    flips = [Extension(mechanisms, {**outcome.extension.values,
                                    name: next(v for v in OPEN_READINGS[name] if v != outcome.extension.values[name])})
             for name in BUILD_READINGS]
    return _decisive(inputs, outcome, executor.map(fit, [_refit_task(inputs, mechanisms, e) for e in flips]))


def _task(inputs: SelectionInputs, mechanisms: tuple[str, ...], start: FitOutcome,
          fitted_alone: Mapping[str, float] | None = None) -> FitTask:
    """Fit these mechanisms with every calibrated value free again, from the reference: the
    reference's calibration may have absorbed the cause into any of them (a back pressure
    into k_T and J_t as well as C_v), so the candidate has the reference's freedom and its
    own on top; a parameter of theirs identification reported as evidence starts at its value.

    fitted_alone (rounds after the first): the added mechanism's values from its own round-1
    fit, which searched its valleys from every one of its starts; the candidate starts there,
    once, instead of searching them again from each start."""
    own = {p.name for m in mechanisms for p in MECHANISM_BY_ID[m].parameters}
    seeded = {n: v for n, v in inputs.starts.items() if n in own and n not in start.extension.values}
    begin = Extension(mechanisms, {**start.extension.values, **seeded, **(fitted_alone or {})})
    return _refit_task(inputs, mechanisms, begin)


def _own_values(mechanism: str, outcome: FitOutcome) -> dict[str, float]:
    """The values outcome fitted to the mechanism's own parameters."""
    own = {p.name for p in MECHANISM_BY_ID[mechanism].parameters}
    return {k: v for k, v in outcome.extension.values.items() if k in own}


def _pool(mechanisms: Sequence[str], selected: Sequence[str]) -> tuple[str, ...]:
    partners = {m for s in selected for c in confounded_with(s) for m in c.members}
    return tuple(m for m in mechanisms if m not in selected and m not in partners)


def _round(number: int, inputs: SelectionInputs, reference: FitOutcome, pool: Sequence[str],
           outcomes: Sequence[FitOutcome]) -> Round:
    ranked = sorted((_candidate(inputs, reference, len(pool), m, o) for m, o in zip(pool, outcomes)),
                    key=lambda cand: -cand.comparison.relative_gain)
    checked, accepted, before = [], None, None
    for cand in ranked:
        if accepted is None and cand.significant:
            before = before or _evidence(inputs, reference)
            cand = _checked(cand, inputs, reference, before)
            if cand.contradiction is None:
                accepted = cand
        checked.append(cand)
    return Round(number, reference, tuple(checked), accepted)


def _candidate(inputs: SelectionInputs, reference: FitOutcome, tests: int, mechanism: str,
               outcome: FitOutcome) -> Candidate:
    comparison = compare(inputs.held_out, reference.predictions, outcome.predictions)
    return Candidate(mechanism, outcome, comparison, comparison.significant(tests))


def _evidence(inputs: SelectionInputs, outcome: FitOutcome) -> BalanceEvidence:
    """The training runs' balances under a fitted model."""
    ext = outcome.extension
    return balance_evidence(inputs.train_measured, inputs.nominal.with_values(ext.model_overrides(), "diagnosis"),
                            ext.skews_s())


def _checked(cand: Candidate, inputs: SelectionInputs, reference: FitOutcome, before: BalanceEvidence) -> Candidate:
    mechanism = MECHANISM_BY_ID[cand.added]
    if mechanism.is_measurement:
        return Candidate(cand.added, cand.outcome, cand.comparison, cand.significant, None, True)
    if mechanism.balance == REFILL:
        reason = refill_contradiction(mechanism, inputs.train, reference.predictions, cand.outcome.predictions)
        return Candidate(cand.added, cand.outcome, cand.comparison, cand.significant, reason, True)
    reason = contradiction(mechanism, before, _evidence(inputs, cand.outcome))
    return Candidate(cand.added, cand.outcome, cand.comparison, cand.significant, reason, True)
