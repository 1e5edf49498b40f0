"""Hidden-effect cases on random rig variants, and the found/missed table over seeds.

A case: a rig drawn from daq/sim/variants.py (tests/diagnose_rig.py's ``rig_truth``: every
open choice drawn, the paper's values scattered) with one library mechanism hidden on top
at a seeded random magnitude (``draw_mechanisms``: clearly present), or the tank pressure
(``return_pressure``), or nothing, or the unlisted windage term; recorded (3 loads x 2
accumulators, 2 s at 2 kHz, white noise and 14-bit counts) and diagnosed from the run
files alone, against the paper's parameter set. The truth stays here: the diagnosis sees
the files.

``outcome`` judges a diagnosis the way issue 11 asks:

- a mechanism is *found* when it is named first, or is a declared alternative of the
  first finding (confounded), and the final model removes at least half of the held-out
  error above the noise (``above_noise``: sqrt(NRMSE^2 - noise^2), the part a model can
  remove) of the channel the hidden effect affects most (``affected_channel``: the rig simulated with
  and without it on the held-out conditions, the largest difference against the noise;
  the judge knows the truth, the diagnosis does not);
- a null variant passes when no library cause is claimed (on a rig with the structural
  differences, the accumulator's gas short of its shell may be: the rig has it);
- the windage passes when it is reported as ``unknown`` on the rotor balance.

With ``--identify`` the campaign is recorded through the CAN path with the open-circuit and
offline runs identification needs (``record_through_can(identifiable=True)``), the nominal
model is identified on the training runs (campaign/analysis/calibration.py) and its values
enter the calibration as priors, its evidence as starts (model/diagnosis/priors.py); the
diagnosis compares the same six sine runs. ``--no-priors`` identifies but passes neither
on (the calibration before issue 21, from the identified set). With ``--structure`` every rig
also has the variants' structural differences from the model's laws (issue 21:
``draw_variant(structure=True)``: a progressive valve opening, Boes' law on gauge pressure, gas
short of the accumulator's shell, a turbulent share of the motor's leakage).

Run ``python tests/diagnose_cases.py SEED... [--max-causes N] [--json-dir DIR] [--cases CASE,...]
[--identify [--no-priors]] [--jobs N] [--structure]`` for the table (docs/diagnosis.md has one); ``--jobs 2``
diagnoses two cases at once, a process each (the same results, the machine's 2 cores kept busy).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import multiprocessing
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from campaign.analysis.calibration import calibrate_nominal  # noqa: E402
from campaign.analysis.diagnosis import read_archive  # noqa: E402
from model import load_parameters  # noqa: E402
from model.diagnosis import Settings, diagnose  # noqa: E402
from model.diagnosis.split import split_runs  # noqa: E402
from model.executor import Executor, executor_for  # noqa: E402
from tests.diagnose_rig import affected_channel, record_direct, record_through_can, rig_truth  # noqa: E402

LISTED = ("motor_back_pressure", "shaft_misalignment", "rectifier_drop", "entrained_air", "accumulator_precharge",
          "motor_leakage", "return_pressure")
NONE, WINDAGE = "none", "windage"
GAS_SHARE = "accumulator_gas_share"
"""The library's one structural variant (daq/sim/variants.py draws it with the structure)."""
ETA_V = "eta_v_nominal"


def case_truth(case: str, seed: int, structure: bool = False) -> tuple[dict[str, float], dict[str, float]]:
    """(the rig's overrides: variant and hidden effect, the hidden effect alone)."""
    return rig_truth(seed, case, structure)


def diagnosed_case(root: Path, case: str, seed: int, executor: Executor, through_can: bool = False,
                   mechanisms: tuple[str, ...] | None = None, max_causes: int = 2, identify: bool = False,
                   priors: bool = True, structure: bool = False) -> dict:
    """Record the case and diagnose it from its run files; the JSON."""
    truth, _ = case_truth(case, seed, structure)
    settings = Settings(mechanisms=mechanisms or Settings().mechanisms, max_causes=max_causes)
    if identify:
        archive = record_through_can(root / f"{case}-{seed}", truth, seed=seed, identifiable=True)
        return identified_diagnosis(archive, executor, settings, priors)
    record = record_through_can if through_can else record_direct
    archive = record(root / f"{case}-{seed}", truth, seed=seed)
    runs, aside = read_archive(archive)
    assert not aside and len(runs) == 6
    return diagnose(runs, load_parameters(), executor, settings).to_json()


def identified_diagnosis(archive: Path, executor: Executor, settings: Settings, priors: bool) -> dict:
    """The six sine runs diagnosed against the set identified on their training share, the
    open-circuit and the offline runs (identification's values and evidence passed on, if priors)."""
    runs, _ = read_archive(archive)
    sine = [r for r in runs if r.kind == "sine"]
    assert len(sine) == 6
    split = split_runs(sine, settings.train_fraction, settings.hold_out)
    others = [r.run_id for r in runs if r.kind != "sine"]
    nominal = calibrate_nominal(archive, [*split.train, *others], load_parameters())
    paper = load_parameters()  # eta_v from 2 s unsettled runs fails (docs/diagnosis.md, Limits): the paper's
    nominal = replace(nominal, params=nominal.params.with_values({ETA_V: paper[ETA_V]}, origin="the paper's"))
    if priors:
        settings = replace(settings, identified=nominal.identified)
    d = diagnose(sine, nominal.params, executor, settings, split)
    return {**d.to_json(), "nominal": {"source": nominal.source},
            "identified_pool": nominal.identified.to_json()}


def outcome(js: dict, case: str, seed: int, structure: bool = False) -> dict:
    """How the diagnosis did on this case (see the module's docstring)."""
    findings = js["findings"]
    named = [f["cause"] for f in findings if f["cause"] != "unknown"]
    worst = js["model_error"]["nominal"]["worst_channel"]
    if case in LISTED:
        split = js["split"]
        worst = affected_channel(seed, case, {split["condition"]: split["held_out_levels"]},
                                 list(js["model_error"]["nominal"]["channels"]), structure)
    before = js["model_error"]["nominal"]["channels"][worst]["nrmse"]
    after = js["model_error"]["final"]["channels"][worst]["nrmse"]
    noise = js["model_error"]["nominal"]["channels"][worst]["noise_nrmse"]
    row = {"case": case, "named": named, "unknown": [f"{f['balance']}:{f['term']}" for f in findings
                                                     if f["cause"] == "unknown"],
           "channel": worst, "nrmse_before": before, "nrmse_after": after, "noise_nrmse": noise,
           "removed": 1.0 - above_noise(after, noise) / above_noise(before, noise) if before > noise else 0.0,
           "noise_multiple_before": js["model_error"]["nominal"]["noise_multiple"],
           "noise_multiple_after": js["model_error"]["final"]["noise_multiple"],
           "bounds": [f"{b['name']}:{b['side']}{'!' if b['data_want'] != 'inside' else ''}"
                      for b in js.get("at_bound", {}).get("final", [])]}
    if case == NONE:  # on a structural rig its gas short of the shell is the rig's, not a false claim
        row["structure_named"] = structure and named == [GAS_SHARE]
        row["passed"] = not named or row["structure_named"]
    elif case == WINDAGE:
        row["passed"] = any(f["cause"] == "unknown" and f["balance"] == "rotor" for f in findings) and not named
    else:
        first = findings[0] if findings else None
        row["first"] = first["cause"] if first else None
        row["confounded"] = bool(first and first["cause"] != case and case in first["alternatives"])
        row["passed"] = bool(first and (first["cause"] == case or case in first["alternatives"])
                             and row["removed"] >= 0.5)
    return row


def above_noise(nrmse: float, noise_nrmse: float) -> float:
    """The part of a held-out NRMSE a model can remove: what is left above the measurement
    noise (which no model predicts), sqrt(NRMSE^2 - noise^2)."""
    return math.sqrt(max(nrmse * nrmse - noise_nrmse * noise_nrmse, 0.0))


def null_units_tests(js: dict) -> tuple[int, int]:
    """(round-1 candidates whose paired t beats the discrepancy level, candidates tested)."""
    from model.diagnosis.significance import ALPHA_UNITS

    cands = js["ranking"][0]["candidates"]
    return sum(c["p_units"] < ALPHA_UNITS / len(cands) for c in cands), len(cands)


CASES = (*LISTED, NONE, WINDAGE)


def table(seeds: list[int], max_causes: int = 2, json_dir: Path | None = None,
          cases: tuple[str, ...] = CASES, identify: bool = False, priors: bool = True, jobs: int = 1,
          structure: bool = False) -> str:
    """The found/missed table of these cases over these seeds, as markdown (each
    diagnosis's JSON kept in json_dir, if given). jobs > 1: that many cases diagnosed at
    once, each in a process of its own with its fits in that process (the same diagnoses:
    each depends on its seed and case alone); jobs = 1: one at a time, its fits on 2
    worker processes."""
    rows = []
    units_hits = units_total = 0
    work = [(seed, case, max_causes, identify, priors, structure) for seed in seeds for case in cases]
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) if jobs > 1 else \
            contextlib.nullcontext() as pool:
        results = pool.map(_diagnosed_alone, work) if pool else map(_diagnosed_in_turn, work)
        for (seed, case, *_), js in zip(work, results):
            if json_dir:
                json_dir.mkdir(parents=True, exist_ok=True)
                (json_dir / f"{case}-{seed}.json").write_text(json.dumps(js, indent=1, default=str))
            row = {**outcome(js, case, seed, structure), "seed": seed, "hidden": case_truth(case, seed, structure)[1]}
            if case == NONE:
                hits, total = null_units_tests(js)
                units_hits, units_total = units_hits + hits, units_total + total
            rows.append(row)
            print(_line(row), flush=True)
    return "\n".join(["| case | seed | hidden | outcome | named | channel | NRMSE before -> after (noise, excess removed) "
                      "| x noise before -> after | final on a bound (! pressed) |",
                      "|---|---|---|---|---|---|---|---|---|"] + [_line(r) for r in rows]
                     + ["", f"null variants: {units_hits} of {units_total} round-1 candidates passed the paired "
                            "t-test alone"])


def _diagnosed_alone(job: tuple[int, str, int, bool, bool, bool]) -> dict:
    """One case's diagnosis JSON, its fits in this process (a job of table's pool)."""
    seed, case, max_causes, identify, priors, structure = job
    with executor_for(None, 1) as ex, tempfile.TemporaryDirectory() as tmp:
        return diagnosed_case(Path(tmp), case, seed, ex, max_causes=max_causes, identify=identify, priors=priors,
                              structure=structure)


def _diagnosed_in_turn(job: tuple[int, str, int, bool, bool, bool]) -> dict:
    """One case's diagnosis JSON, its fits on 2 worker processes."""
    seed, case, max_causes, identify, priors, structure = job
    with executor_for(None, 2) as ex, tempfile.TemporaryDirectory() as tmp:
        return diagnosed_case(Path(tmp), case, seed, ex, max_causes=max_causes, identify=identify, priors=priors,
                              structure=structure)


def _line(row: dict) -> str:
    verdict = "found" if row["passed"] else "missed"
    if row["case"] == NONE:
        verdict = "nothing claimed" if row["passed"] else "false claim"
        if row.get("structure_named"):
            verdict = "the rig's gas share named"
    elif row.get("confounded") and row["passed"]:
        verdict = "found (confounded)"
    named = (", ".join(row["named"] + row["unknown"]) or "-").replace("|", "\\|")  # a markdown cell
    hidden = ", ".join(f"{k} = {v:.3g}" for k, v in row.get("hidden", {}).items()) or "-"
    return (f"| {row['case']} | {row['seed']} | {hidden} | {verdict} | {named} | {row['channel']} | "
            f"{row['nrmse_before']:.4f} -> {row['nrmse_after']:.4f} (noise {row['noise_nrmse']:.4f}, "
            f"{row['removed']:.0%} of the excess removed) | "
            f"{row['noise_multiple_before']:.1f} -> {row['noise_multiple_after']:.1f} | "
            f"{', '.join(row['bounds']) or '-'} |")


def _arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="The found/missed table over seeds (docs/diagnosis.md).")
    parser.add_argument("seeds", type=int, nargs="*", default=[1, 2], help="rig seeds (default: 1 2)")
    parser.add_argument("--max-causes", type=int, default=2)
    parser.add_argument("--json-dir", type=Path, help="write each diagnosis's JSON here, CASE-SEED.json")
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of: {', '.join(CASES)}")
    parser.add_argument("--identify", action="store_true", help="record through CAN and identify first (priors)")
    parser.add_argument("--no-priors", action="store_true", help="with --identify: identify, pass nothing on")
    parser.add_argument("--jobs", type=int, default=1, help="cases diagnosed at once, a process each")
    parser.add_argument("--structure", action="store_true",
                        help="rigs with the structural differences from the model's laws too (daq/sim/variants.py)")
    args = parser.parse_args()
    unknown = sorted(set(args.cases.split(",")) - set(CASES))
    if unknown:
        parser.error(f"--cases: unknown {unknown}; cases: {', '.join(CASES)}")
    return args


if __name__ == "__main__":
    a = _arguments()
    print(table(a.seeds, a.max_causes, a.json_dir, tuple(a.cases.split(",")), a.identify, not a.no_priors, a.jobs,
                a.structure))
