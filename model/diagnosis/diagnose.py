"""The diagnosis: calibrate and hold out, show what the simulation gets wrong, name the
cause, look beyond the library, extend the model, measure the gain (issue 6).

    diagnosis = diagnose(runs, nominal, executor)    # runs: MeasuredRun, nominal: ParameterSet
    diagnosis.to_json()                              # significant, baseline, findings, unexplained, ...
    diagnosis.extended                               # the nominal set with the selected extensions

``nominal`` is the paper's model with its parameters as identified (the caller's choice:
the paper's set, or one identified on the training runs). The diagnosis re-calibrates the
nominal parameters a mechanism could alias (model/mechanisms.py's ``CALIBRATED``) on the
training runs, in the reference model and in every candidate alike; every term the paper
does not have is a finding it must justify on held-out runs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from model.comparison.grid import DEFAULT_RATE_HZ, PreparedRun, prepare
from model.comparison.measured_run import MeasuredRun
from model.diagnosis.balances import BalanceData, balance_data
from model.diagnosis.bounds import bounds_json, bounds_sentence
from model.diagnosis.discrepancy import describe, model_error
from model.diagnosis.evidence import balance_evidence
from model.diagnosis.findings import (
    held_out_nrmse,
    leftover_terms,
    named_finding,
    unknown_findings,
)
from model.diagnosis.fitting import FitOutcome, Jacobian
from model.diagnosis.gain import held_out_errors
from model.diagnosis.metrics import channel_metrics
from model.diagnosis.priors import Identified
from model.diagnosis.readings import ReadingChoice
from model.diagnosis.rivals import rivals_json, told_apart, told_apart_sentence
from model.diagnosis.selection import (
    DEFAULT_MAX_CAUSES,
    REFERENCE_FITS,
    Round,
    SelectionInputs,
    forward_selection,
)
from model.diagnosis.sparse import SparseFit
from model.diagnosis.split import DEFAULT_TRAIN_FRACTION, Split, split_runs
from model.executor import Counted, Executor
from model.mechanisms import MECHANISM_BY_ID, MECHANISMS, Extension
from model.parameters import ParameterSet
from model.progress import Progress

NOISE_MULTIPLE = 3.0
"""A channel's held-out NRMSE above this many times its noise NRMSE is structure left."""
MIN_LEFT_NRMSE = 0.005


@dataclass(frozen=True)
class Settings:
    train_fraction: float = DEFAULT_TRAIN_FRACTION
    hold_out: Mapping[str, Sequence[float | None]] | None = None
    rate_hz: float = DEFAULT_RATE_HZ
    max_causes: int = DEFAULT_MAX_CAUSES
    mechanisms: tuple[str, ...] = tuple(m.id for m in MECHANISMS)
    jacobian: Jacobian = Jacobian.SENSITIVITIES
    """How the fits take their Jacobian (fitting.py: the exact sensitivities, or differences to compare)."""
    identified: Identified = field(default_factory=Identified)
    """What identification determined (priors of every fit) and the evidence it reported
    (starts of the matching mechanisms' fits): model/diagnosis/priors.py."""


@dataclass
class Diagnosis:
    split: Split
    nominal: ParameterSet
    baseline: FitOutcome
    rounds: list[Round]
    final: FitOutcome
    prepared: dict[str, PreparedRun] = field(repr=False)
    nominal_fits: dict[str, SparseFit] = field(repr=False)
    final_fits: dict[str, SparseFit] = field(repr=False)
    findings: list[dict] = field(default_factory=list)
    unexplained: list[dict] = field(default_factory=list)
    phases_s: dict[str, float] = field(default_factory=dict)
    """Wall time of each phase (s): preparation, reference, round_N, recalibration_N, balances."""
    identified: Identified = field(default_factory=Identified)
    readings: tuple[ReadingChoice, ...] = ()
    """The build readings the reference chose, each against its other value (readings.py)."""

    @property
    def train(self) -> list[PreparedRun]:
        return [self.prepared[r] for r in self.split.train]

    @property
    def held_out(self) -> list[PreparedRun]:
        return [self.prepared[r] for r in self.split.held_out]

    @property
    def extension(self) -> Extension:
        return self.final.extension

    @property
    def extended(self) -> ParameterSet:
        """The nominal set with the selected extensions' fitted values."""
        return self.nominal.with_values(self.extension.model_overrides(), origin="regen diagnose")

    @property
    def significant(self) -> bool:
        return bool(self.findings)

    @property
    def calibrated_nominal(self) -> ParameterSet:
        """The nominal set with the reference model's re-calibrated values."""
        return self.nominal.with_values(self.baseline.extension.calibrated(), origin="regen diagnose calibration")

    def model_errors(self) -> dict[str, dict]:
        """How far the calibrated nominal and the final model are from the held-out runs."""
        return {"nominal": model_error(self.held_out, self.baseline.predictions),
                "final": model_error(self.held_out, self.final.predictions)}

    def to_json(self) -> dict:
        held = self.held_out
        before = held_out_errors(held, self.baseline.predictions)
        after = held_out_errors(held, self.final.predictions)
        errors = self.model_errors()
        return {
            "summary": self.summary(errors),
            "model_error": errors,
            "significant": self.significant,
            "baseline": held_out_nrmse(held, self.baseline.predictions),
            "findings": self.findings,
            "unexplained": self.unexplained,
            "calibration": {"nominal": {k: self.nominal[k] for k in self.baseline.extension.calibrated()},
                            "reference": self.baseline.extension.calibrated(),
                            "final": self.final.extension.calibrated()},
            "at_bound": {"reference": bounds_json(self.baseline, self.nominal),
                         "final": bounds_json(self.final, self.nominal)},
            "identified": self.identified.to_json(),
            "readings": [r.to_json() for r in self.readings],
            "split": self.split.to_json(),
            "power_efficiency": {k: {"error_before": before[k], "error_after": after[k]} for k in before},
            "skews_s": self.extension.skews_s(),
            "ranking": [_ranking_row(r) for r in self.rounds],
            "rivals": rivals_json(self.rounds, self.findings, self.nominal, held, self.final),
            "wall_time_s": dict(self.phases_s),
        }

    def summary(self, errors: Mapping[str, Mapping] | None = None) -> str:
        """How wrong the model is, where, what explains it, and what is left."""
        errors = errors or self.model_errors()
        lead = describe(errors["nominal"], "The calibrated nominal model")
        left = [u for u in self.unexplained if u["kind"] == "channel"]
        tail = (" Left unexplained: " + "; ".join(f"{u['channel']} ({u['nrmse'] / u['noise_nrmse']:.1f}x its noise)"
                                                  for u in left) + "." if left else "")
        tail += self._located(errors["final"]) + self._structure() + self._unconfirmed() + self._readings()
        recalibrate = self._recalibrate()
        if not self.findings:
            return lead + " " + self._nothing(errors["nominal"]) + tail + recalibrate
        named = [f["cause"] for f in self.findings if f["cause"] != "unknown"]
        unknown = [f"{f['term']} in the {f['balance']} balance" for f in self.findings if f["cause"] == "unknown"]
        parts = []
        if named:
            parts.append("named cause(s): " + ", ".join(named))
        if unknown:
            parts.append("an effect the library does not have: " + "; ".join(unknown))
        after = " " + describe(errors["final"], f"With {' and '.join(named)}, the model") if named else ""
        rivals = told_apart_sentence(told_apart(self.rounds, self.findings, self.held_out))
        return lead + " Significant on held-out runs; " + "; ".join(parts) + "." + rivals + after + tail + recalibrate

    def _recalibrate(self) -> str:
        """Which nominal values the balances point at: re-identify those identification did not
        determine; one it determined is no wrong value but a place the model's structure is short."""
        suspects = sorted({u["nominal_parameter"] for u in self.unexplained if u.get("nominal_parameter")})
        known = [s for s in suspects if s in self.identified.values]
        unknown = [s for s in suspects if s not in self.identified.values]
        out = (f" The balances point at the nominal {', '.join(unknown)}: re-identify before reading more "
               "into the residuals." if unknown else "")
        if known:
            out += (f" The balances also lean on {', '.join(known)}, which identification determined (held within its "
                    "interval here): not the value but the model's structure around it is short.")
        return out

    def _located(self, final_error: Mapping) -> str:
        """Where the final model stays above the noise: its worst channel, condition and phase,
        and the balance whose residual is largest against its flux on the training runs."""
        if final_error["noise_multiple"] <= NOISE_MULTIPLE or not self.final_fits:
            return ""
        worst = max(self.final_fits.values(), key=lambda f: f.residual_rms / f.flux_rms if f.flux_rms > 0 else 0.0)
        share = worst.residual_rms / worst.flux_rms if worst.flux_rms > 0 else 0.0
        return (" " + describe(final_error, "What is left: the final model").removesuffix(".")
                + f"; of the balances, the {worst.balance} balance's residual is the largest, {share:.2%} of its flux.")

    def _structure(self) -> str:
        """The values the final model's calibration leaves pressed against a bound."""
        return bounds_sentence(self.final, self.nominal, "The final model's calibration")

    def _readings(self) -> str:
        """Each build reading chosen, and whether the held-out runs determine it."""
        return "".join(" " + r.sentence() for r in self.readings)

    def _unconfirmed(self) -> str:
        """Evidence identification reported that no finding confirms."""
        named = {p.name for f in self.findings if f["cause"] != "unknown" for p in MECHANISM_BY_ID[f["cause"]].parameters}
        left = [n for n in self.identified.evidence if n not in named]
        return "".join(f" Identification reported {n} = {self.identified.evidence[n].value:.4g} "
                       f"{self.identified.evidence[n].unit} as evidence; the matching mechanism's fit started there and "
                       "is not claimed on the held-out runs." for n in left)

    def _nothing(self, nominal_error: Mapping) -> str:
        best = self.rounds[0].candidates[0] if self.rounds and self.rounds[0].candidates else None
        tail = f" {_why_not(best.added, best.comparison, len(self.rounds[0].candidates))}" if best else ""
        if nominal_error["noise_multiple"] <= NOISE_MULTIPLE:
            return "Nothing beats the measurement noise on the held-out runs: no cause is claimed." + tail
        return ("No cause in the library beats both the noise and the model's own discrepancy on held-out strokes: "
                "no cause is claimed, and the error above is unexplained." + tail)


def _why_not(cause: str, c, tests: int) -> str:
    """Why the best candidate is no finding, in the terms of significance.py's rules
    (Bonferroni over the round's ``tests`` candidates)."""
    from model.diagnosis.significance import ALPHA, ALPHA_UNITS, MIN_NOISE_DROP, MIN_RELATIVE_GAIN

    if c.p_noise >= ALPHA / tests:
        return (f"The best candidate, {cause}, does not beat the measurement noise on the held-out runs "
                f"(z = {c.z:.1f}, p = {c.p_noise:.2g}; a finding needs p < {ALPHA / tests:.2g}).")
    if c.p_units >= ALPHA_UNITS / tests:
        return (f"The best candidate, {cause}, beats the noise (z = {c.z:.1f}) but not the model's own discrepancy: "
                f"paired over {c.units} held-out strokes, t = {c.t_units:.1f}, p = {c.p_units:.2g} "
                f"(a finding needs p < {ALPHA_UNITS / tests:.2g}, {ALPHA_UNITS:g} over {tests} candidates).")
    return (f"The best candidate, {cause}, beats the measurement noise (z = {c.z:.1f}) but by too little to matter: "
            f"it cut the held-out error by {c.relative_gain:.0%} (a finding needs {MIN_RELATIVE_GAIN:.0%}) and the "
            f"most improved channel's NRMSE by {c.nrmse_drop:.2%} of its range, {c.noise_drop:.1f}x its noise (a finding "
            f"needs {MIN_NOISE_DROP:g}x).")


def _ranking_row(rnd: Round) -> dict:
    return {
        "round": rnd.number,
        "reference": rnd.reference.extension.label(),
        "accepted": rnd.accepted.added if rnd.accepted else None,
        "candidates": [{
            "cause": c.added, "relative_gain": c.comparison.relative_gain, "z": c.comparison.z,
            "p_value": c.comparison.p_value, "p_noise": c.comparison.p_noise, "t_units": c.comparison.t_units,
            "p_units": c.comparison.p_units, "units": c.comparison.units,
            "units_improved": c.comparison.units_improved, "noise_drop": c.comparison.noise_drop, "significant": c.significant, "contradiction": c.contradiction,
            "parameters": c.outcome.extension.own_values(),
            "calibration": c.outcome.extension.calibrated(),
            "ci95": {n: list(v) for n, v in c.outcome.ci95.items()},
        } for c in rnd.candidates],
    }


def diagnose(runs: Sequence[MeasuredRun], nominal: ParameterSet, executor: Executor,
             settings: Settings = Settings(), split: Split | None = None, progress: Progress | None = None) -> Diagnosis:
    """The whole diagnosis of these runs against the nominal model (split by the
    settings unless given: a caller that calibrates on the training runs splits first).
    progress counts the model fits: the reference and the first round's candidates are
    known at the start, each later round's when the round before accepts a cause."""
    split = split or split_runs(runs, settings.train_fraction, settings.hold_out)
    if progress is not None:
        executor = Counted(executor, progress, expected=REFERENCE_FITS + len(settings.mechanisms))
    started = time.perf_counter()
    by_id = {r.run_id: r for r in runs}
    prepared = {r.run_id: prepare(r, settings.rate_hz) for r in runs}
    train_measured = tuple(by_id[r] for r in split.train)
    inputs = SelectionInputs(nominal, tuple(prepared[r] for r in split.train),
                             tuple(prepared[r] for r in split.held_out), train_measured,
                             settings.mechanisms, settings.max_causes, jacobian=settings.jacobian,
                             priors=settings.identified.priors(),
                             starts={n: e.value for n, e in settings.identified.evidence.items()})
    phases_s = {"preparation": time.perf_counter() - started}
    selection = forward_selection(inputs, executor)
    baseline, rounds, final = selection.baseline, selection.rounds, selection.final
    phases_s.update(inputs.phases_s)
    started = time.perf_counter()
    accepted = [r for r in rounds if r.accepted]
    extended = nominal.with_values(final.extension.model_overrides(), origin="regen diagnose")
    reference = nominal.with_values(baseline.extension.calibrated(), origin="regen diagnose calibration")
    nominal_fits = balance_evidence(train_measured, reference).fits
    final_fits = balance_evidence(train_measured, extended, final.extension.skews_s()).fits
    held_balances = [d for r in split.held_out for d in balance_data(by_id[r], extended, final.extension.skews_s())]
    diagnosis = Diagnosis(split, nominal, baseline, rounds, final, prepared, nominal_fits, final_fits,
                          identified=settings.identified, readings=selection.readings)
    diagnosis.findings = [named_finding(r, final, rounds[0], diagnosis.held_out, nominal_fits, nominal, len(split.train),
                                        settings.identified)
                          for r in accepted] + unknown_findings(final_fits, held_balances)
    diagnosis.unexplained = _unexplained(diagnosis, held_balances)
    diagnosis.phases_s = {**phases_s, "balances": time.perf_counter() - started}
    return diagnosis


def _unexplained(d: Diagnosis, held_balances: list[BalanceData]) -> list[dict]:
    """What structure is left after the final model."""
    accepted = list(d.extension.mechanisms)
    items = leftover_terms(d.final_fits, held_balances, accepted)
    for rnd in d.rounds:
        for c in rnd.candidates:
            if c.contradiction:
                items.append({"kind": "contradicted", "cause": c.added,
                              "description": f"{c.added} cut the held-out error by {c.comparison.relative_gain:.0%} "
                                             f"but is not claimed: {c.contradiction}"})
    items += _channels_left(d)
    return items


def _channels_left(d: Diagnosis) -> list[dict]:
    """Held-out channels whose error stays well above their noise."""
    out = []
    for c, value in held_out_nrmse(d.held_out, d.final.predictions).items():
        runs = [r for r in d.held_out if c in r.channels]
        noise = math.sqrt(sum((r.noise_std[c] / r.scale[c]) ** 2 for r in runs) / len(runs))
        if value < max(NOISE_MULTIPLE * noise, MIN_LEFT_NRMSE):
            continue
        metrics = [channel_metrics(r, d.final.predictions[r.run_id])[c] for r in runs]
        lag = sum(m.phase_lag_s for m in metrics) / len(metrics)
        bias = sum(m.bias_fraction for m in metrics) / len(metrics)
        out.append({"kind": "channel", "channel": c, "nrmse": value, "noise_nrmse": noise, "phase_lag_s": lag,
                    "bias_fraction": bias,
                    "description": (f"{c}: held-out NRMSE {value:.4f} against a noise floor of {noise:.4f} "
                                    f"(mean bias {bias:+.2%} of range, phase lag {lag * 1e3:+.1f} ms)")})
    return out
