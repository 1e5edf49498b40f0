"""What the balances say about a candidate: support, contradiction, or something else.

A term selected in a balance's residual (model/diagnosis/sparse.py) is of one of three
kinds:

- a signature term of a mechanism in the library (model/mechanisms.py);
- a calibration term: its coefficient would only correct a nominal parameter (a residual
  proportional to omega in the rotor balance is an error in C_v, to dI/dt in the circuit
  an error in L_in), which is the identification's business, not a new cause;
- a generic term: neither. A generic term left in a balance is an effect the library
  does not have, reported as cause ``unknown`` with the balance and the term.

A candidate is contradicted when, with its fitted extension in the model, its own
balance (the rotor or the circuit: ``CLOSING_BALANCES``) still shows a generic term: it may lower the prediction error, but not for its
own reason (a constant friction torque fitted to a drag growing as omega |omega| leaves
the curvature behind); or when its own balance closes worse with it than without it: it
then lowers the prediction error by putting a term into the balance that the measured
signals do not have (a back pressure fitted to a rig's numerical error in the pressures
adds a torque the shaft never felt).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.comparison.grid import PreparedRun
from model.comparison.measured_run import MeasuredRun
from model.diagnosis.balances import TERMS, balance_data
from model.diagnosis.refill import refill_error
from model.diagnosis.sparse import SelectedTerm, SparseFit, sparse_fit
from model.mechanisms import Mechanism, signature_owners
from model.parameters import ParameterSet

SIGNATURE, CALIBRATION, GENERIC = "signature", "calibration", "generic"
CLOSING_BALANCES = ("rotor", "generator_circuit")
"""Balances that close to the noise on a rig, where a generic term left beside a fitted
candidate contradicts it. The motor node closes to about 2 % of the motor flow (pressure
derivatives times compliances, the build switches of node volume and hose loss): a generic
term there is as likely the balance's own error, so only "closes worse" contradicts a
motor-node candidate."""
Predictions = Mapping[str, Mapping[str, np.ndarray]]


def kind_of(balance: str, term: str) -> str:
    """signature, calibration or generic."""
    if signature_owners(balance, term):
        return SIGNATURE
    known = {t.name: t for t in TERMS[balance]}
    return CALIBRATION if known[term].calibrates else GENERIC


def calibrated_parameter(balance: str, term: str) -> str:
    return {t.name: t for t in TERMS[balance]}[term].calibrates


def selected_kind(balance: str, term: SelectedTerm) -> str:
    """A selected term's kind, its aliases counted: the most specific one wins."""
    kinds = {kind_of(balance, n) for n in (term.name, *term.aliases)}
    for kind in (SIGNATURE, CALIBRATION, GENERIC):
        if kind in kinds:
            return kind
    return GENERIC


@dataclass(frozen=True)
class BalanceEvidence:
    """The balances of some runs under one parameter set."""

    fits: dict[str, SparseFit]
    """The sparse model of each balance's residual."""
    sums: dict[str, float]
    """Each balance's residual sum of squares, in its unit squared."""


def balance_evidence(runs: Sequence[MeasuredRun], params: ParameterSet,
                     skews_s: Mapping[str, float] | None = None) -> BalanceEvidence:
    """Every balance the runs allow: its sparse model and how well it closes."""
    data = [d for run in runs for d in balance_data(run, params, skews_s)]
    balances = list(dict.fromkeys(d.balance for d in data))
    per = {b: [d for d in data if d.balance == b] for b in balances}
    return BalanceEvidence({b: sparse_fit(b, per[b]) for b in balances},
                           {b: float(sum(d.residual @ d.residual for d in per[b])) for b in balances})


def generic_terms(fit: SparseFit) -> list[SelectedTerm]:
    return [t for t in fit.selected if selected_kind(fit.balance, t) == GENERIC]


def contradiction(mechanism: Mechanism, without: BalanceEvidence, with_it: BalanceEvidence) -> str | None:
    """Why the balances contradict this mechanism (fitted: with_it; the model before it:
    without), or None."""
    b = mechanism.balance
    fit = with_it.fits.get(b)
    if fit is None:
        return None
    left = generic_terms(fit) if b in CLOSING_BALANCES else []
    if left:
        names = ", ".join(t.name for t in left)
        return f"with {mechanism.id} fitted, the {b} balance still shows {names}, a term no mechanism in the library has"
    if with_it.sums[b] > without.sums[b]:
        ratio = (with_it.sums[b] / without.sums[b]) ** 0.5 if without.sums[b] > 0 else float("inf")
        return (f"with {mechanism.id} fitted, the {b} balance closes worse (residual RMS x{ratio:.2f}): the "
                "measured signals do not have the term it adds")
    return None


def refill_contradiction(mechanism: Mechanism, train: Sequence[PreparedRun], without: Predictions,
                         with_it: Predictions) -> str | None:
    """A tank-pressure candidate is contradicted when, fitted, it does not bring the
    refilling chamber's predicted pressure closer to the measured one on the training runs
    (model/diagnosis/refill.py)."""
    before, after = refill_error(train, without), refill_error(train, with_it)
    if before is None or after is None or after.rms_pa < before.rms_pa:
        return None
    return (f"with {mechanism.id} fitted, the refilling chamber's pressure moves away from the measurement "
            f"(RMS {before.rms_pa / 1e5:.3f} -> {after.rms_pa / 1e5:.3f} bar): it is not the tank pressure")


def support(mechanism: Mechanism, nominal_fits: Mapping[str, SparseFit]) -> list[tuple[str, SelectedTerm]]:
    """The (balance, term) pairs of the nominal model's residuals that are this mechanism's signature."""
    found = []
    for balance, terms in mechanism.signatures.items():
        fit = nominal_fits.get(balance)
        if fit is None:
            continue
        found += [(balance, t) for t in fit.selected if {t.name, *t.aliases} & set(terms)]
    return found
