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
balance still shows a generic term: it may lower the prediction error, but not for its
own reason (a constant friction torque fitted to a drag growing as omega |omega| leaves
the curvature behind).
"""

from __future__ import annotations

from typing import Mapping, Sequence

from model.diagnosis.balances import TERMS, balance_data
from model.diagnosis.runs import MeasuredRun
from model.diagnosis.sparse import SelectedTerm, SparseFit, sparse_fit
from model.mechanisms import Mechanism, signature_owners
from model.parameters import ParameterSet

SIGNATURE, CALIBRATION, GENERIC = "signature", "calibration", "generic"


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


def balance_fits(runs: Sequence[MeasuredRun], params: ParameterSet,
                 skews_s: Mapping[str, float] | None = None) -> dict[str, SparseFit]:
    """The sparse model of every balance the runs allow."""
    data = [d for run in runs for d in balance_data(run, params, skews_s)]
    return {b: sparse_fit(b, [d for d in data if d.balance == b]) for b in dict.fromkeys(d.balance for d in data)}


def generic_terms(fit: SparseFit) -> list[SelectedTerm]:
    return [t for t in fit.selected if selected_kind(fit.balance, t) == GENERIC]


def contradiction(mechanism: Mechanism, fits: Mapping[str, SparseFit]) -> str | None:
    """Why the balances contradict this mechanism (with it fitted), or None."""
    fit = fits.get(mechanism.balance)
    if fit is None:
        return None
    left = generic_terms(fit)
    if not left:
        return None
    names = ", ".join(t.name for t in left)
    return (f"with {mechanism.id} fitted, the {mechanism.balance} balance still shows {names}, "
            f"a term no mechanism in the library has")


def support(mechanism: Mechanism, nominal_fits: Mapping[str, SparseFit]) -> list[tuple[str, SelectedTerm]]:
    """The (balance, term) pairs of the nominal model's residuals that are this mechanism's signature."""
    found = []
    for balance, terms in mechanism.signatures.items():
        fit = nominal_fits.get(balance)
        if fit is None:
            continue
        found += [(balance, t) for t in fit.selected if {t.name, *t.aliases} & set(terms)]
    return found
