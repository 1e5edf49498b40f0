"""Executing campaigns on the simulated rig: the whole CLI path, Ctrl-C, SIGKILL and resume."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from campaign.execution.backends import BACKENDS, UnknownBackend, load_backend
from campaign.execution.execute import CampaignProgress, Interrupted, execute_plan, open_rig
from campaign.execution.folder import start_folder
from campaign.execution.journal import Journal
from campaign.planning.plan import build_plan
from campaign.planning.predict import Predictor
from campaign.planning.spec import load_campaign
from daq.archive import Archive
from daq.runfile import RunFile
from tests.cli import REGEN

QUICK = Path(__file__).resolve().parent.parent / "campaigns" / "quick.toml"
SHORT = Path(__file__).resolve().parent / "campaigns" / "resume.toml"


def planned_ids(archive: Path) -> list[str]:
    return [run["run_id"] for run in json.loads((archive / "plan.json").read_text())["runs"]]


def test_quick_campaign_runs_end_to_end_through_the_cli(tmp_path, regen):
    archive = tmp_path / "quick"
    proc = regen("run", str(QUICK), "--backend", "sim", "--out", str(archive), "--yes")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ids = planned_ids(archive)
    runs = {run.run_id: run for run in Archive(archive).runs()}
    assert sorted(runs) == sorted(ids)
    assert all(run.state == "complete" for run in runs.values())
    kinds = {run.kind for run in runs.values()}
    assert kinds == {"sine", "open_circuit", "offline_generator"}
    sweep = next(run for run in runs.values() if run.kind == "sine")
    assert sweep.gaps().empty
    assert sweep.channel("speed_rad_s").mean() > 20.0
    assert sweep.conditions["load_ohm"] in (20.0, 40.0)
    assert "k_v" in sweep.parameters_toml and 'name = "quick"' in sweep.campaign_toml
    status = tmp_path / "status.json"
    assert regen("status", str(archive), "--json", str(status)).returncode == 0
    assert {r["state"] for r in json.loads(status.read_text())["runs"]} == {"complete"}


def _wait_for(condition, proc, timeout_s=120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.005)


def _wait_for_running(archive: Path, run_index: int, proc, timeout_s=120.0) -> None:
    """Until the journal says the run_index-th run has started (and is not finished)."""
    deadline = time.monotonic() + timeout_s
    journal = archive / "journal.jsonl"
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
        if journal.exists():
            events = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
            started = [e for e in events if e.get("event") == "start"]
            if len(started) > run_index:
                return
        time.sleep(0.02)
    raise AssertionError("the run never started")


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGKILL, marks=pytest.mark.slow), signal.SIGINT])
def test_interrupted_run_resumes_with_no_run_lost_or_duplicated(tmp_path, sig, regen):
    archive = tmp_path / "quick"
    proc = subprocess.Popen([*REGEN, "run", str(SHORT), "--out", str(archive), "--yes"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    _wait_for_running(archive, 1, proc)
    _wait_for(lambda: any(p.name.endswith(".h5.partial") for p in archive.iterdir()), proc)  # recording
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == 130, out
        assert "--resume" in out
    else:
        assert proc.returncode == -signal.SIGKILL
    records = Journal(archive / "journal.jsonl").records()
    assert sum(r.state == "complete" for r in records.values()) >= 1
    assert any(r.state == "incomplete" for r in records.values())

    resumed = regen("run", str(SHORT), "--out", str(archive), "--yes", "--resume")
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    runs = list(Archive(archive).runs())
    ids = [run.run_id for run in runs]
    assert sorted(ids) == sorted(planned_ids(archive))  # each run once: none lost, none duplicated
    assert all(run.state == "complete" for run in runs)
    superseded = [p.name for p in (archive / "superseded").iterdir()]
    assert len(superseded) == 1 and superseded[0].endswith("-attempt1.h5.partial"), superseded  # kept, not deleted
    records = Journal(archive / "journal.jsonl").records()
    assert max(r.attempts for r in records.values()) == 2


def test_ctrl_c_leaves_the_simulated_rig_on_hold_with_the_load_open(tmp_path):
    campaign = load_campaign(SHORT)
    from model import load_parameters

    plan = build_plan(campaign, Predictor(load_parameters()))
    folder = start_folder(tmp_path / "a", SHORT, plan.as_json(), load_parameters().to_toml())
    seen = []

    def ctrl_c_mid_sweep(run, t_s, live):
        seen.append(run.run_id)
        if run.kind == "sweep" and t_s > run.rest_s + run.settle_s + 0.2:  # in the record window
            raise KeyboardInterrupt

    with open_rig(campaign, "sim", None, lambda text: True) as (rig, operator):
        with pytest.raises(Interrupted):
            execute_plan(plan, folder, rig, operator, CampaignProgress(block=ctrl_c_mid_sweep))
        sim = operator.hands.sim
        time.sleep(0.1)
        assert sim.actuator.state == "HOLDING"
        assert sim.load_bank.load_ohm is None
        assert sim.drive.speed_rad_s is None
    interrupted = [r for r in Journal(folder.journal_path).records().values() if r.state == "incomplete"]
    assert len(interrupted) == 1 and "Ctrl-C" in interrupted[0].reason
    partial = [p for p in (tmp_path / "a").iterdir() if p.name.endswith(".h5.partial")]
    assert [p.name for p in partial] == [f"{interrupted[0].run_id}.h5.partial"]  # recording had begun: kept
    kept = RunFile(partial[0])
    assert kept.kind == "sine" and kept.state == "aborted" and "Ctrl-C" in kept.end_reason and kept.n_samples > 0


def test_a_plan_predicted_to_exceed_a_limit_is_refused_before_anything_moves(tmp_path, regen):
    campaign_file = tmp_path / "tight.toml"
    campaign_file.write_text(QUICK.read_text().replace("manual_step_s = 60", "manual_step_s = 60\n\n[limits]\ncurrent_max_a = 2.0"))
    proc = regen("run", str(campaign_file), "--out", str(tmp_path / "a"), "--yes")
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "current" in proc.stdout + proc.stderr
    assert not (tmp_path / "a").exists()


def test_a_live_limit_violation_trips_the_interlock(tmp_path):
    """The rig differs from the prediction (hidden: 30 bar of motor back pressure): the
    live pressure passes a limit the plan respected; the run stops safely, failed."""
    from campaign.execution.execute import InterlockTripped, SimOptions
    from daq.hal import RigLimits
    from model import load_parameters

    campaign = load_campaign(SHORT)
    campaign = type(campaign)(**{**campaign.__dict__, "limits": RigLimits(pressure_max_pa=75e5)})
    plan = build_plan(campaign, Predictor(load_parameters()))
    assert not plan.violations
    folder = start_folder(tmp_path / "a", SHORT, plan.as_json(), load_parameters().to_toml())
    with open_rig(campaign, "sim", SimOptions(hidden_overrides={"back_pressure_pa": 30e5}), lambda text: True) as (rig, operator):
        with pytest.raises(InterlockTripped, match="p_"):
            execute_plan(plan, folder, rig, operator, CampaignProgress())
        time.sleep(0.1)
        assert operator.hands.sim.actuator.state == "HOLDING"
        assert operator.hands.sim.load_bank.load_ohm is None
    failed = [r for r in Journal(folder.journal_path).records().values() if r.state == "failed"]
    assert len(failed) == 1 and "interlock" in failed[0].reason and "pressure_max_pa" in failed[0].reason


@pytest.mark.slow
def test_demo_runs_every_step_and_says_where_the_results_are(tmp_path, regen):
    out = tmp_path / "demo"
    proc = regen("demo", "--out", str(out), timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    title = "regen demo: where the results are"
    table = "".join(proc.stdout.rpartition(title)[2].split()).replace("│", "")  # folded paths, joined again
    assert title in proc.stdout and f"{out}/diagnosis/diagnosis.html" in table and f"{out}/plan.json" in table
    for result in ("plan.json", "status.json", "identified.toml", "etav.json", "report/report.html", "diagnosis.json"):
        assert (out / result).exists(), result
    assert json.loads((out / "diagnosis.json").read_text())["significant"] is False  # the simulated rig is the model


def test_backends_come_from_the_registry_and_an_unknown_one_is_named():
    assert set(BACKENDS) == {"sim", "can"}
    assert {name: load_backend(name).simulated for name in BACKENDS} == {"sim": True, "can": False}
    with pytest.raises(UnknownBackend, match="rig backend 'pcan' not supported; choose one of sim, can"):
        load_backend("pcan")
