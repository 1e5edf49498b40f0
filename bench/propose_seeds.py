"""Validation of `regen diagnose --propose` over seeds: propose -> run -> diagnose (issue 22).

For each seed, a random rig variant (tests/diagnose_rig.py's ``rig_truth``) with one cause
hidden from a confounded set of the library (the Coulomb torque, the motor back pressure,
the tank pressure: ``CASES``, one per seed in turn) records the narrow archive in which
they are confounded (six 2 s runs at 1 Hz, 25 mm: 11, 20 and 40 ohm on 0.16 and 0.5 L,
``record_direct``). It is diagnosed (the confounded set's three mechanisms, one cause);
the next campaign is proposed from the diagnosis (campaign/analysis/proposal.py, the
budget below, the separating runs alone: no precision runs) and its runs recorded on the
same rig into the archive; so is, into a copy,
a random design of the same cost drawn from the same feasible grid. Both archives are
diagnosed again, the new runs held out (``new_runs_held_out``: the condition whose levels
they alone have, so the rivals, calibrated on the archive, are judged on the runs designed
to tell them apart; the default split would put them among the training runs). A seed
succeeds when the hidden cause is named first and the held-out runs tell it from every
declared alternative (the JSON's rivals.told_apart). Prints a row per
seed as it finishes, and the paired (exact McNemar) test of proposed against random.

Each diagnosis takes minutes on 2 cores: run with nice, as many seeds as time allows.

Run: nice -n 10 .venv/bin/python bench/propose_seeds.py [--seeds 1 2 3] [--budget-min 10] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/diagnose_rig.py records the runs

from campaign.analysis.diagnosis import read_archive  # noqa: E402
from campaign.analysis.proposal import next_campaign  # noqa: E402
from campaign.execution.simulated_run import run_conditions  # noqa: E402
from campaign.planning.grid import planned_run  # noqa: E402
from daq.runfile import ChannelInfo, write_run  # noqa: E402
from daq.sim.rig import RIG_RTOL  # noqa: E402
from model import load_parameters, simulate  # noqa: E402
from model.design.candidates import CandidateRun, experiment  # noqa: E402
from model.design.greedy import Budget  # noqa: E402
from model.diagnosis import Settings, diagnose  # noqa: E402
from model.executor import executor_for  # noqa: E402
from tests.diagnose_rig import CAMPAIGN, RECORDED, SAMPLE_RATE_HZ, measure, record_direct, rig_truth  # noqa: E402

CASES = ("shaft_misalignment", "motor_back_pressure", "return_pressure")
SETTINGS = Settings(mechanisms=CASES, max_causes=1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 21)))
    ap.add_argument("--budget-min", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="keep the archives and a JSON line per seed here")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="propose-seeds-"))
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with executor_for(None, args.workers) as ex:
        for seed in args.seeds:
            row = one_seed(seed, CASES[seed % len(CASES)], out, args.budget_min, ex)
            rows.append(row)
            print(json.dumps(row), flush=True)
            with (out / "rows.jsonl").open("a") as f:
                f.write(json.dumps(row) + "\n")
    summarise(rows)


def one_seed(seed: int, case: str, out: Path, budget_min: float, ex) -> dict:
    started = time.perf_counter()
    truth, hidden = rig_truth(seed, case)
    root = out / f"{case}-{seed}"
    archive = record_direct(root / "archive", truth, seed=seed)
    (archive / "campaign.toml").write_text(CAMPAIGN.format(settle_s=0.5, record_s=2.0, tag=f"p{seed}",
                                                           rate=SAMPLE_RATE_HZ, loads=[11, 20, 40],
                                                           accumulators=[0.16, 0.5]))
    before = diagnosed(archive, ex, SETTINGS)
    nxt = next_campaign(before, archive, load_parameters(), load_parameters(), budget_min, precision=False)
    proposed = [r.run for r in nxt.proposal.runs]
    random_design = random_runs(nxt.grid, nxt.proposal.cost_s, Budget(budget_min * 60.0, 60.0), seed)
    copy = root / "random"
    shutil.copytree(archive, copy)
    record_runs(archive, truth, proposed, seed, "p")
    record_runs(copy, truth, random_design, seed, "q")
    after = diagnosed(archive, ex, new_runs_held_out(proposed))
    after_random = diagnosed(copy, ex, new_runs_held_out(random_design))
    return {"seed": seed, "case": case, "hidden": hidden, "rivals": list(nxt.rivals),
            "before": verdict(before, case), "proposed": [r.label() for r in proposed],
            "cost_s": nxt.proposal.cost_s,
            "pairs": [{"pair": list(v.pair), "design": v.design, "feasible": v.feasible,
                       "sensor": v.sensor.sensor.description if v.sensor else None} for v in nxt.proposal.pairs],
            "random": [r.label() for r in random_design], "grid": len(nxt.grid),
            "after": verdict(after, case), "after_random": verdict(after_random, case),
            "wall_s": time.perf_counter() - started}


def diagnosed(archive: Path, ex, settings: Settings) -> dict:
    runs, _ = read_archive(archive)
    return diagnose(runs, load_parameters(), ex, settings).to_json()


ARCHIVE_LEVELS = {"load_ohm": {11.0, 20.0, 40.0}, "frequency_hz": {1.0}, "amplitude_m": {0.025},
                  "accumulator_l": {0.16, 0.5}}
"""The narrow archive's conditions (record_direct's defaults)."""


def new_runs_held_out(runs: list[CandidateRun]) -> Settings:
    """The settings that hold out exactly the new runs: the first condition whose levels
    among them the archive does not have (the default split if there is none)."""
    for condition, old in ARCHIVE_LEVELS.items():
        levels = {getattr(r, condition) for r in runs}
        if runs and not levels & old:
            return replace(SETTINGS, hold_out={condition: sorted(levels, key=lambda v: -1.0 if v is None else v)})
    return SETTINGS


def verdict(js: dict, case: str) -> dict:
    named = [f["cause"] for f in js["findings"] if f["cause"] != "unknown"]
    apart = js["rivals"].get("told_apart", {})
    first = named[0] if named else None
    return {"named": first, "told_apart": {k: v["separated"] for k, v in apart.items()},
            "success": first == case and bool(apart) and all(v["separated"] for v in apart.values())}


def random_runs(grid, cost_s: float, budget: Budget, seed: int) -> list[CandidateRun]:
    """Runs drawn at random from the feasible grid until the next would cost more than cost_s."""
    rng = np.random.default_rng([seed, 22])
    chosen: list[CandidateRun] = []
    for k in rng.permutation(len(grid)):
        if budget.cost_s([*chosen, grid[k]]) <= cost_s:
            chosen.append(grid[k])
    return chosen


def record_runs(archive: Path, truth: dict, runs, seed: int, tag: str) -> None:
    """Each run on the rig from rest over settle + record; its record window into a run file."""
    nominal = load_parameters()
    rig = nominal.with_values(truth, origin="hidden")
    rng = np.random.default_rng([seed, 99])
    for k, c in enumerate(runs):
        exp = experiment(c)
        sol = simulate(rig, exp, SAMPLE_RATE_HZ, rtol=RIG_RTOL)
        window = sol.time_s >= c.settle_s - 1e-9
        t = sol.time_s[window] - sol.time_s[window][0]
        recorded = [ch for ch in RECORDED if c.load_ohm is not None or ch != "current_a"]
        channels = {ch: measure(ch, t, sol.channels[ch][window], rng, 0.0) for ch in recorded}
        run_id = f"{tag}{k}-{planned_run(c).run_id}"
        write_run(archive / f"{run_id}.h5", t, channels, run_conditions(sol.conditions),
                  kind="sine" if c.kind == "sweep" else "open_circuit", sample_rate_hz=SAMPLE_RATE_HZ,
                  run_id=run_id, campaign_id="proposed", channel_info=[ChannelInfo.nominal(ch) for ch in recorded],
                  parameters_toml=nominal.to_toml("nominal parameters (the rig's truth is hidden)"))


def summarise(rows: list[dict]) -> None:
    design = [r["after"]["success"] for r in rows]
    rand = [r["after_random"]["success"] for r in rows]
    only_design = sum(d and not q for d, q in zip(design, rand))
    only_random = sum(q and not d for d, q in zip(design, rand))
    p = binomtest(only_design, only_design + only_random, 0.5, alternative="greater").pvalue \
        if only_design + only_random else 1.0
    print(f"seeds: {len(rows)}; proposed design succeeds on {sum(design)} ({np.mean(design):.0%}), random designs "
          f"of the same cost on {sum(rand)} ({np.mean(rand):.0%}); discordant {only_design} vs {only_random}, "
          f"exact McNemar one-sided p = {p:.3g}; before the new runs {sum(r['before']['success'] for r in rows)}")


if __name__ == "__main__":
    main()
