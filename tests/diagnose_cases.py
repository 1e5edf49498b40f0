"""Hidden-effect cases on random rig variants, and the found/missed table over seeds.

A case: a rig variant (tests/diagnose_rig.py's ``draw_variant``: the paper's values
scattered, no generator drag, no closed-valve leakage) with one library mechanism hidden
on top at a seeded random magnitude (``hidden_effect``), or none, or the unlisted windage
term; recorded (3 loads x 2 accumulators, 3 s at 10 kHz, white noise and 14-bit counts)
and diagnosed from the run files alone. The truth stays here: the diagnosis sees the
files.

``outcome`` judges a diagnosis the way issue 11 asks:

- a mechanism is *found* when it is named first, or is a declared alternative of the
  first finding (confounded), and the final model at least halves the held-out NRMSE of
  the channel the hidden effect affects most (the calibrated nominal model's channel
  furthest above its noise);
- a null variant passes when no library cause is claimed;
- the windage passes when it is reported as ``unknown`` on the rotor balance.

Run ``python tests/diagnose_cases.py SEEDS`` for the table (docs/diagnosis.md has one).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from campaign.analysis.diagnosis import read_archive  # noqa: E402
from model import load_parameters  # noqa: E402
from model.diagnosis import Settings, diagnose  # noqa: E402
from model.executor import Executor, executor_for  # noqa: E402
from tests.diagnose_rig import draw_variant, record_direct, record_through_can  # noqa: E402

LISTED = ("motor_back_pressure", "shaft_misalignment", "rectifier_drop", "entrained_air", "accumulator_precharge",
          "motor_leakage", "return_pressure")
NONE, WINDAGE = "none", "windage"


def hidden_effect(mechanism: str, rng: np.random.Generator) -> dict[str, float]:
    """A magnitude an engineer would care about, drawn at random."""
    draw = {
        "motor_back_pressure": lambda: {"back_pressure_pa": rng.uniform(1.0e5, 3.0e5),
                                        "back_pressure_pa_s_m3": rng.uniform(0.5e9, 1.5e9)},
        "shaft_misalignment": lambda: {"coulomb_torque_nm": rng.uniform(0.1, 0.4)},
        "rectifier_drop": lambda: {"rectifier_drop_v": rng.uniform(1.0, 2.0)},
        "entrained_air": lambda: {"air_ratio": rng.uniform(0.003, 0.02)},
        "accumulator_precharge": lambda: {"p_precharge_gauge_pa": rng.choice([rng.uniform(12e5, 16e5),
                                                                               rng.uniform(24e5, 28e5)])},
        "motor_leakage": lambda: {"leak_speed_m3_s_pa_rad": rng.uniform(1.5e-14, 5e-14)},
        "return_pressure": lambda: {"return_gauge_pa": rng.uniform(0.0, 0.3e5)},
        WINDAGE: lambda: {"quadratic_drag_nm_s2_rad2": rng.uniform(1.5e-5, 4e-5)},
        NONE: lambda: {},
    }
    return draw[mechanism]()


def case_truth(case: str, seed: int) -> tuple[dict[str, float], dict[str, float]]:
    """(the rig's overrides: variant and hidden effect, the hidden effect alone)."""
    hidden = hidden_effect(case, np.random.default_rng([seed, len(case)]))
    return {**draw_variant(seed), **hidden}, hidden


def diagnosed_case(root: Path, case: str, seed: int, executor: Executor, through_can: bool = False,
                   mechanisms: tuple[str, ...] | None = None) -> dict:
    """Record the case and diagnose it from its run files; the JSON."""
    truth, _ = case_truth(case, seed)
    record = record_through_can if through_can else record_direct
    archive = record(root / f"{case}-{seed}", truth, seed=seed)
    runs, aside = read_archive(archive)
    assert not aside and len(runs) == 6
    settings = Settings(mechanisms=mechanisms) if mechanisms else Settings()
    return diagnose(runs, load_parameters(), executor, settings).to_json()


def outcome(js: dict, case: str) -> dict:
    """How the diagnosis did on this case (see the module's docstring)."""
    findings = js["findings"]
    named = [f["cause"] for f in findings if f["cause"] != "unknown"]
    worst = js["model_error"]["nominal"]["worst_channel"]
    before = js["model_error"]["nominal"]["channels"][worst]["nrmse"]
    after = js["model_error"]["final"]["channels"][worst]["nrmse"]
    row = {"case": case, "named": named, "unknown": [f"{f['balance']}:{f['term']}" for f in findings
                                                     if f["cause"] == "unknown"],
           "channel": worst, "nrmse_before": before, "nrmse_after": after,
           "noise_multiple_before": js["model_error"]["nominal"]["noise_multiple"],
           "noise_multiple_after": js["model_error"]["final"]["noise_multiple"]}
    if case == NONE:
        row["passed"] = not named
    elif case == WINDAGE:
        row["passed"] = any(f["cause"] == "unknown" and f["balance"] == "rotor" for f in findings) and not named
    else:
        first = findings[0] if findings else None
        row["first"] = first["cause"] if first else None
        row["confounded"] = bool(first and first["cause"] != case and case in first["alternatives"])
        row["passed"] = bool(first and (first["cause"] == case or case in first["alternatives"])
                             and after <= 0.5 * before)
    return row


def null_units_tests(js: dict) -> tuple[int, int]:
    """(round-1 candidates whose paired t beats the discrepancy level, candidates tested)."""
    from model.diagnosis.significance import ALPHA_UNITS

    cands = js["ranking"][0]["candidates"]
    return sum(c["p_units"] < ALPHA_UNITS / len(cands) for c in cands), len(cands)


def table(seeds: list[int]) -> str:
    """The found/missed table over these seeds, as markdown."""
    rows = []
    units_hits = units_total = 0
    with executor_for(None, 2) as ex, tempfile.TemporaryDirectory() as tmp:
        for case in (*LISTED, NONE, WINDAGE):
            for seed in seeds:
                js = diagnosed_case(Path(tmp), case, seed, ex)
                row = {**outcome(js, case), "seed": seed}
                if case == NONE:
                    hits, total = null_units_tests(js)
                    units_hits, units_total = units_hits + hits, units_total + total
                rows.append(row)
                print(_line(row), flush=True)
    return "\n".join(["| case | seed | outcome | named | channel | NRMSE before -> after | x noise before -> after |",
                      "|---|---|---|---|---|---|---|"] + [_line(r) for r in rows]
                     + ["", f"null variants: {units_hits} of {units_total} round-1 candidates passed the paired "
                            "t-test alone"])


def _line(row: dict) -> str:
    verdict = "found" if row["passed"] else "missed"
    if row["case"] == NONE:
        verdict = "nothing claimed" if row["passed"] else "false claim"
    elif row.get("confounded") and row["passed"]:
        verdict = "found (confounded)"
    named = ", ".join(row["named"] + row["unknown"]) or "-"
    return (f"| {row['case']} | {row['seed']} | {verdict} | {named} | {row['channel']} | "
            f"{row['nrmse_before']:.4f} -> {row['nrmse_after']:.4f} | "
            f"{row['noise_multiple_before']:.1f} -> {row['noise_multiple_after']:.1f} |")


if __name__ == "__main__":
    print(table([int(s) for s in sys.argv[1:]] or [1, 2]))
