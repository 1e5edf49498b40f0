"""The diagnosis as findings: what was found, how sure, what it gains, what is left.

A named finding is a round's accepted candidate (model/diagnosis/selection.py), with the
parameters of the final joint fit, the held-out NRMSE per channel before and after it,
its declared confounded alternatives with the measurement that would separate them, and
a sentence of evidence. An ``unknown`` finding is a generic term (model/diagnosis/evidence.py)
left in a balance of the final model on the training runs that also explains at least
``MIN_HELD_OUT_SHARE`` of that balance's residual on the held-out runs; it has no gain,
since the model has no such term to simulate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.comparison.grid import PreparedRun, nrmse
from model.diagnosis.balances import BALANCE_UNITS, TERMS, BalanceData
from model.diagnosis.bounds import bounds_json, unit_of
from model.diagnosis.evidence import (
    SIGNATURE,
    calibrated_parameter,
    generic_terms,
    selected_kind,
    support,
)
from model.diagnosis.fitting import FitOutcome
from model.diagnosis.priors import Identified
from model.diagnosis.refill import refill_error
from model.diagnosis.selection import Candidate, Round
from model.diagnosis.sparse import SelectedTerm, SparseFit, term_prediction
from model.mechanisms import MECHANISM_BY_ID, REFILL, confounded_with, signature_owners
from model.parameters import ParameterSet

MIN_HELD_OUT_SHARE = 0.2
Predictions = Mapping[str, Mapping[str, np.ndarray]]


def held_out_nrmse(runs: Sequence[PreparedRun], predictions: Predictions) -> dict[str, float]:
    """Per channel, the RMS over the runs of each run's NRMSE."""
    per_channel: dict[str, list[float]] = {}
    for run in runs:
        for c, v in nrmse(run, predictions[run.run_id]).items():
            per_channel.setdefault(c, []).append(v * v)
    return {c: float(math.sqrt(np.mean(v))) for c, v in per_channel.items()}


def gain_table(runs: Sequence[PreparedRun], before: Predictions, after: Predictions) -> dict[str, dict[str, float]]:
    b, a = held_out_nrmse(runs, before), held_out_nrmse(runs, after)
    return {c: {"nrmse_before": b[c], "nrmse_after": a[c]} for c in b}


def named_finding(rnd: Round, final: FitOutcome, first_round: Round, held_out: Sequence[PreparedRun],
                  nominal_fits: Mapping[str, SparseFit], nominal: ParameterSet, n_train: int,
                  identified: Identified = Identified()) -> dict:
    """One accepted cause, in the JSON form of issue 6, with the values its fit left on a
    bound (model/diagnosis/bounds.py) and whether identification saw it."""
    cand = rnd.accepted
    assert cand is not None
    m = MECHANISM_BY_ID[cand.added]
    names = [p.name for p in m.parameters if p.name in final.extension.values]
    confounded = confounded_with(m.id)
    alternatives = sorted({x for c in confounded for x in c.members} - {m.id})
    return {
        "cause": m.id,
        "balance": m.balance,
        "term": m.term,
        "parameters": {n: final.extension.values[n] for n in names},
        "calibration": {n: final.extension.values[n] for n in m.aliases if n in final.extension.values},
        "ci95": {n: list(final.ci95[n]) for n in names if n in final.ci95},
        "units": {n: unit_of(n, nominal) for n in names},
        "gain": gain_table(held_out, rnd.reference.predictions, cand.outcome.predictions),
        "alternatives": alternatives,
        "separating_measurement": "; ".join(c.separating_measurement for c in confounded) or None,
        "evidence": _evidence(cand, rnd, first_round, nominal_fits, n_train, confounded, held_out)
                    + "".join(f" {saw}." for n in names if (saw := identified.saw(n))),
        "at_bound": bounds_json(cand.outcome, nominal),
    }


def _evidence(cand: Candidate, rnd: Round, first_round: Round, nominal_fits: Mapping[str, SparseFit],
              n_train: int, confounded, held_out: Sequence[PreparedRun]) -> str:
    m = MECHANISM_BY_ID[cand.added]
    c = cand.comparison
    on_top = "" if rnd.number == 1 else f" on top of {', '.join(rnd.reference.extension.mechanisms)}"
    aliases = f", with {', '.join(m.aliases)} re-fitted alongside" if m.aliases else ""
    parts = [f"fitted on {n_train} training runs{on_top}{aliases}, {m.id} cut the weighted held-out error of "
             f"{c.runs} runs by {c.relative_gain:.0%} (z = {c.z:.1f} against the measurement noise; paired "
             f"t = {c.t_units:.1f} over {c.units} held-out cycles, {c.units_improved} better, against the model's "
             f"discrepancy; {c.runs_improved} of {c.runs} runs better)"]
    if m.balance == REFILL:
        parts.append(_refill_sentence(held_out, rnd.reference.predictions, cand.outcome.predictions))
    else:
        parts.append(_balance_sentence(m, nominal_fits))
    linked = {x for conf in confounded for x in conf.members} - {m.id}
    for other in (x for x in first_round.candidates if x.added in linked):
        pair = [conf.reason for conf in confounded if {m.id, other.added} <= set(conf.members)]
        reasons = pair or [f"through {', '.join(sorted(linked - {other.added}))}: " +
                           " and ".join(conf.reason for conf in confounded)]
        parts.append(f"{other.added}, which the rig's sensors cannot tell from it, cut the error by "
                     f"{other.comparison.relative_gain:.0%} alone: {'; '.join(reasons)}")
    return "; ".join(parts) + "."


def _refill_sentence(held_out: Sequence[PreparedRun], before: Predictions, after: Predictions) -> str:
    a, b = refill_error(held_out, before), refill_error(held_out, after)
    if a is None or b is None:
        return "the chamber pressures were not recorded, so the refilling chamber does not confirm it"
    return (f"the refilling chamber's pressure (the lower of p_cap_pa and p_rod_pa), its signature, was "
            f"{a.rms_pa / 1e5:.3f} bar RMS off on the held-out runs (mean {a.bias_pa / 1e5:+.3f} bar) and "
            f"{b.rms_pa / 1e5:.3f} bar with it")


def _balance_sentence(m, nominal_fits: Mapping[str, SparseFit]) -> str:
    if m.is_measurement:
        return "a time offset acts on the comparison, not on a balance"
    found = support(m, nominal_fits)
    if not found:
        return f"the balances do not resolve it (none of its signature terms is selected in the {m.balance} residual)"
    return "; ".join(
        f"the nominal {b} balance's residual is explained by {t.name} (coefficient {t.coefficient:.4g} "
        f"{_coefficient_unit(b, t.name)}, {t.contribution:.2%} of the balance's flux), its signature"
        for b, t in found)


def _coefficient_unit(balance: str, term: str) -> str:
    unit = {t.name: t.unit for t in TERMS[balance]}[term]
    top = BALANCE_UNITS[balance]
    return top if unit == "1" else f"{top}/({unit})"


@dataclass(frozen=True)
class HeldOutShare:
    """What a balance term explains on the held-out runs beyond the fit's other terms: the
    drop in the residual's sum of squares when it joins them, as a share of the residual's
    own sum of squares (``of_residual``, the criterion: it can exceed 1 where the others,
    without it, overshoot, as ω beside ω|ω|) and of what the others leave (``of_left``,
    at most 1: what the report quotes)."""

    of_residual: float
    of_left: float


def held_out_share(term: SelectedTerm, fit: SparseFit, held: Sequence[BalanceData]) -> HeldOutShare:
    """Share of the held-out balance residual's sum of squares this term (with the
    training coefficients) explains beyond the fit's other terms: the drop in the
    residual's sum of squares when it is added to them. With the others present, a term
    whose effect a re-calibrated nominal value partly cancels (windage against C_v) is
    credited with what it explains, not blamed for the cancelled part."""
    data = [d for d in held if d.balance == fit.balance]
    if not data:
        return HeldOutShare(math.nan, math.nan)
    others = SparseFit(fit.balance, tuple(t for t in fit.selected if t is not term), fit.residual_rms, fit.flux_rms,
                       fit.explained)
    y, with_it = term_prediction(fit, data)
    _, without = term_prediction(others, data)
    left_without, left_with = float((y - without) @ (y - without)), float((y - with_it) @ (y - with_it))
    drop, total = left_without - left_with, float(y @ y)
    return HeldOutShare(drop / total if total > 0 else 0.0, drop / left_without if left_without > 0 else 0.0)


def unknown_findings(final_fits: Mapping[str, SparseFit], held: Sequence[BalanceData]) -> list[dict]:
    """Generic terms left in the final model's balances that hold on held-out runs."""
    out: list[dict] = []
    for balance, fit in final_fits.items():
        for t in generic_terms(fit):
            share = held_out_share(t, fit, held)
            if not share.of_residual >= MIN_HELD_OUT_SHARE:
                continue
            unit = _coefficient_unit(balance, t.name)
            aliases = f" (equivalently {', '.join(t.aliases)})" if t.aliases else ""
            out.append({
                "cause": "unknown", "balance": balance, "term": t.name,
                "parameters": {"coefficient": t.coefficient}, "ci95": {"coefficient": list(t.ci95)},
                "units": {"coefficient": unit}, "gain": {}, "alternatives": [], "separating_measurement": None,
                "evidence": (f"the {balance} balance of the final model, computed from the measured signals of the "
                             f"training runs, keeps a term {t.name}{aliases} with coefficient {t.coefficient:.4g} "
                             f"{unit} ({t.contribution:.2%} of the balance's flux); with that coefficient it "
                             f"removes {share.of_left:.0%} of what the fit's other terms leave of the balance's residual "
                             "on the held-out runs. No mechanism "
                             "in the library produces such a term, so the model cannot simulate it yet."),
            })
    return out


def leftover_terms(final_fits: Mapping[str, SparseFit], held: Sequence[BalanceData], accepted: Sequence[str]) -> list[dict]:
    """Signature terms of mechanisms not accepted, and calibration terms, left in the
    final model's balances and confirmed on held-out runs."""
    out = []
    for balance, fit in final_fits.items():
        for t in fit.selected:
            kind = selected_kind(balance, t)
            if kind == "generic" or held_out_share(t, fit, held).of_residual < MIN_HELD_OUT_SHARE:
                continue
            owners = [o for n in (t.name, *t.aliases) for o in signature_owners(balance, n)]
            if kind == SIGNATURE and set(owners) & set(accepted):
                continue
            param = ""
            if kind == SIGNATURE:
                why = f"the signature of {', '.join(sorted(set(owners)))}, which did not beat the noise on held-out runs"
            else:
                param = next(calibrated_parameter(balance, n) for n in (t.name, *t.aliases)
                             if calibrated_parameter(balance, n))
                why = f"an error in the nominal {param}: re-identify it"
            out.append({"kind": "balance_term", "balance": balance, "term": t.name, "coefficient": t.coefficient,
                        "nominal_parameter": param or None,
                        "description": f"the {balance} balance keeps {t.name} ({t.contribution:.2%} of its flux): {why}"})
    return out
