"""Confounded candidates re-fitted from each other's fits.

The members of the constant-rotor-torque set (model/mechanisms.py's ``CONSTANT_TORQUE``:
the Coulomb torque, the motor back pressure, the tank pressure) put the same constant into
the rotor balance, so a fit of one is a start for the others: the same torque, the same
re-calibrated values, and for the tank pressure the refill preload carried with it (the
refilling chamber's level stays where the partner's fit put it). Each candidate fit is a
least-squares descent in twelve calibrated values and its own, which stops where its
trust region collapses; a member that stopped at a higher training cost than a partner
stopped in a valley of its own starts, not of the data, when the partner's torque is
within its reach. On a 1.61 bar tank (0.52 bar preload) the tank candidate, from its own
starts, stopped at 1.14 bar with the preload at 0 (training cost 1.96e-4) while the
Coulomb torque reached 1.40e-4; from the Coulomb's fit it reaches 1.25e-4, from the back
pressure's 1.24e-4 (the rig's own values: 1.09e-4). The ranking (model/diagnosis/
selection.py) then compares members that each had the others' chance.
"""

from __future__ import annotations

from collections.abc import Sequence

from model.diagnosis.fitting import FitOutcome, FitTask, fit
from model.executor import Executor
from model.mechanisms import (
    CONSTANT_TORQUE,
    Extension,
    confounded_with,
    swapped_constant_torque,
)


def partner_refits(tasks: Sequence[FitTask], outcomes: Sequence[FitOutcome], executor: Executor) -> list[FitOutcome]:
    """``outcomes`` (the fits of ``tasks``, each adding its last mechanism to the round's
    model), each member of the constant-torque set replaced by its re-fit from the partner
    that reached the lowest training cost, when the re-fit costs less."""
    added = [task.mechanisms[-1] for task in tasks]
    jobs, slots = [], []
    for i, (task, outcome) in enumerate(zip(tasks, outcomes)):
        partner = _best_partner(added, outcomes, i)
        if partner is None or outcomes[partner].training_cost >= outcome.training_cost:
            continue
        jobs.append(_from_partner(task, added[partner], outcomes[partner]))
        slots.append(i)
    better = list(outcomes)
    for i, refit in zip(slots, executor.map(fit, jobs)):
        if refit.training_cost < better[i].training_cost:
            better[i] = refit
    return better


def _best_partner(added: Sequence[str], outcomes: Sequence[FitOutcome], i: int) -> int | None:
    """The index of the lowest-cost candidate confounded with candidate i through the
    constant rotor torque, or None."""
    if added[i] not in CONSTANT_TORQUE:
        return None
    linked = {m for c in confounded_with(added[i]) for m in c.members}
    partners = [j for j, m in enumerate(added) if j != i and m in linked and m in CONSTANT_TORQUE]
    return min(partners, key=lambda j: outcomes[j].training_cost, default=None)


def _from_partner(task: FitTask, partner: str, outcome: FitOutcome) -> FitTask:
    """The task started from the partner's fit: its calibrated values and the other
    mechanisms' values, the partner's own parameters swapped for this mechanism's at the
    same constant torque (every value given, so the fit runs from there alone)."""
    values = swapped_constant_torque(partner, task.mechanisms[-1], outcome.extension.values, task.nominal)
    return FitTask(task.mechanisms, task.nominal, task.train, task.predict_runs,
                   Extension(task.mechanisms, values), task.calibrated)
