"""The rival explanations a diagnosis leaves, as data the next campaign's design reads
(model/design/, `regen diagnose --propose`).

Rivals are the first finding's cause and its declared confounded alternatives
(model/mechanisms.py's ``CONFOUNDED``): the rig's sensors could not tell them apart on the
archive. With no finding, the calibrated nominal model (``nominal``) and the round-1
candidates that cut the held-out error at all (at most ``MAX_UNCLAIMED``): a cause too
small to claim and the nominal values that absorb it. Each rival is its round-1 fit alone
on the training runs: its own and its re-calibrated values, and their standard deviations
from the fit's 95 % intervals. Beside them the criterion's noise model: per compared
channel the measurement noise of one sample and the model-form scatter the final model
leaves on the held-out runs (its RMS error beyond the noise), both SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from model.comparison.grid import PreparedRun, nrmse
from model.diagnosis.bounds import unit_of
from model.diagnosis.fitting import FitOutcome
from model.diagnosis.selection import Round
from model.diagnosis.significance import compare
from model.parameters import ParameterSet

NOMINAL = "nominal"
MAX_UNCLAIMED = 2
Z95 = 1.959964


def rival_causes(rounds: Sequence[Round], findings: Sequence[Mapping]) -> list[str]:
    """Which explanations are left (see the module)."""
    if not rounds:
        return []
    fitted = {c.added for c in rounds[0].candidates}
    named = [f for f in findings if f["cause"] != "unknown"]
    if named:
        first = named[0]
        return [first["cause"], *(a for a in first["alternatives"] if a in fitted)]
    gaining = [c.added for c in rounds[0].candidates if c.comparison.relative_gain > 0]
    return [NOMINAL, *gaining[:MAX_UNCLAIMED]] if gaining else []


def told_apart(rounds: Sequence[Round], findings: Sequence[Mapping], held_out: Sequence[PreparedRun]) -> dict[str, dict]:
    """For each declared alternative of the first finding: whether the held-out runs tell
    the named cause from it, by the diagnosis's own test (significance.py: the named cause's
    round-1 fit as model B against the alternative's as model A, Bonferroni over the
    alternatives)."""
    causes = rival_causes(rounds, findings)
    if not causes or causes[0] == NOMINAL:
        return {}
    fits = {c.added: c.outcome for c in rounds[0].candidates}
    named, alternatives = fits[causes[0]], causes[1:]
    out = {}
    for alt in alternatives:
        c = compare(held_out, fits[alt].predictions, named.predictions)
        out[alt] = {"separated": bool(c.significant(len(alternatives))), "relative_gain": c.relative_gain,
                    "z": c.z, "p_noise": c.p_noise, "t_units": c.t_units, "p_units": c.p_units, "units": c.units}
    return out


def told_apart_sentence(apart: Mapping[str, Mapping]) -> str:
    """The summary's sentence on the rivals, or ""."""
    if not apart:
        return ""
    yes = [a for a, v in apart.items() if v["separated"]]
    no = [a for a, v in apart.items() if not v["separated"]]
    parts = []
    if yes:
        parts.append(f"the held-out runs now tell it from {', '.join(yes)} (it beats each on the noise and on the "
                     "strokes)")
    if no:
        parts.append(f"they do not tell it from {', '.join(no)}: regen diagnose --propose designs runs that would")
    return " Of the rival explanations, " + "; ".join(parts) + "."


def rivals_json(rounds: Sequence[Round], findings: Sequence[Mapping], nominal: ParameterSet,
                held_out: Sequence[PreparedRun], final: FitOutcome) -> dict:
    """The JSON's ``rivals``: each rival's values and their spread, the nominal set they
    apply to, the noise model (SI; parameter names carry their units), and whether the
    held-out runs already tell the named cause from each alternative (``told_apart``)."""
    members = []
    for cause in rival_causes(rounds, findings):
        outcome = rounds[0].reference if cause == NOMINAL else next(
            c.outcome for c in rounds[0].candidates if c.added == cause)
        values = outcome.extension.model_overrides()
        std = {n: (hi - lo) / (2 * Z95) for n, (lo, hi) in outcome.ci95.items() if n in values and math.isfinite(hi - lo)}
        members.append({"cause": cause, "values": values, "std": std,
                        "units": {n: unit_of(n, nominal) for n in values}, "training_cost": outcome.training_cost})
    noise, form = noise_model(held_out, final)
    return {"members": members, "nominal_parameters": nominal.values(), "noise_std_si": noise,
            "model_form_std_si": form, "measured_channels": list(noise),
            "told_apart": told_apart(rounds, findings, held_out)}


def noise_model(held_out: Sequence[PreparedRun], final: FitOutcome) -> tuple[dict[str, float], dict[str, float]]:
    """Per channel: the noise of one sample (RMS over the held-out runs) and the final
    model's held-out RMS error beyond it."""
    noise, form = {}, {}
    for c in dict.fromkeys(c for r in held_out for c in r.channels):
        runs = [r for r in held_out if c in r.channels]
        noise[c] = float(math.sqrt(np.mean([r.noise_std[c] ** 2 for r in runs])))
        error = math.sqrt(np.mean([(nrmse(r, final.predictions[r.run_id])[c] * r.scale[c]) ** 2 for r in runs]))
        form[c] = math.sqrt(max(error ** 2 - noise[c] ** 2, 0.0))
    return noise, form
