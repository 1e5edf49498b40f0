"""The journal and the archive folder: states, resume, and survival of a SIGKILL'd writer."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from campaign.execution.folder import (
    ArchiveError,
    open_folder,
    resume_folder,
    start_folder,
)
from campaign.execution.journal import INTERRUPTED, Journal, JournalError
from campaign.planning.plan import ManualStep, Run, expand
from campaign.planning.spec import load_campaign
from daq.runfile import write_run

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "campaigns" / "quick.toml"


@pytest.fixture
def plan():
    return expand(load_campaign(QUICK))


def test_states_attempts_and_reasons(tmp_path):
    with Journal.open_writer(tmp_path / "journal.jsonl") as journal:
        assert journal.start("a") == 1
        journal.finish("a", "failed", "interlock: p_motor_pa 201 bar")
        assert journal.start("a") == 2
        journal.finish("a", "complete")
        journal.start("b")
        journal.finish("b", "incomplete", "stopped by Ctrl-C; recording kept")
        records = journal.records()
    assert (records["a"].state, records["a"].attempts, records["a"].reason) == ("complete", 2, "")
    assert (records["b"].state, records["b"].reason) == ("incomplete", "stopped by Ctrl-C; recording kept")
    assert [r.state for r in Journal(tmp_path / "journal.jsonl").status(["a", "b", "c"])] == ["complete", "incomplete", "pending"]


def test_misuse_is_refused(tmp_path):
    path = tmp_path / "journal.jsonl"
    with Journal.open_writer(path) as journal:
        with pytest.raises(JournalError, match="not started"):
            journal.finish("a", "complete")
        journal.start("a")
        with pytest.raises(JournalError, match="finish state"):
            journal.finish("a", "done")  # type: ignore[arg-type]
        with pytest.raises(JournalError, match="in use"):
            Journal.open_writer(path)
    with pytest.raises(JournalError, match="read-only"):
        Journal(path).start("b")


def test_a_running_run_is_running_while_its_writer_lives_then_incomplete(tmp_path):
    path = tmp_path / "journal.jsonl"
    writer = Journal.open_writer(path)
    writer.start("a")
    assert Journal(path).record("a").state == "running"
    writer.close()
    assert (Journal(path).record("a").state, Journal(path).record("a").reason) == ("incomplete", INTERRUPTED)


def test_pending_skips_complete_runs_and_steps_nobody_needs(tmp_path, plan):
    first_group = [run.run_id for run in plan.groups[0].runs]
    second = plan.groups[1].runs
    with Journal.open_writer(tmp_path / "journal.jsonl") as journal:
        for run_id in first_group:
            journal.start(run_id)
            journal.finish(run_id, "complete")
        journal.start(second[0].run_id)
        journal.finish(second[0].run_id, "failed", "drive fault")
        journal.start(second[1].run_id)
        pending = journal.pending(plan)
    assert isinstance(pending[0], ManualStep) and pending[0].step_id == plan.groups[1].step.step_id
    run_ids = [e.run_id for e in pending if isinstance(e, Run)]
    assert run_ids == [r.run_id for r in plan.runs if r.run_id not in first_group]
    assert len(pending) == len(plan.entries) - len(first_group) - 1


def test_a_torn_last_line_is_ignored_and_cut_off_by_the_next_writer(tmp_path):
    path = tmp_path / "journal.jsonl"
    with Journal.open_writer(path) as journal:
        journal.start("a")
        journal.finish("a", "complete")
    with path.open("ab") as file:
        file.write(b'{"event": "start", "run_id": "b", "att')
    assert set(Journal(path).records()) == {"a"}
    with Journal.open_writer(path) as journal:
        journal.start("b")
    lines = path.read_bytes().splitlines()
    assert [json.loads(line)["run_id"] for line in lines] == ["a", "a", "b"]


def test_a_corrupt_line_before_the_end_is_an_error(tmp_path):
    path = tmp_path / "journal.jsonl"
    path.write_bytes(b'garbage\n{"event": "start", "run_id": "a", "attempt": 1, "time": "t"}\n')
    with pytest.raises(JournalError, match=":1: unreadable"):
        Journal(path).records()


WRITER = textwrap.dedent(
    """
    import sys
    from campaign.execution.journal import Journal

    journal = Journal.open_writer(sys.argv[1])
    for n in range(100_000):
        run_id = f"run-{n}"
        journal.start(run_id)
        journal.finish(run_id, "complete")
        print(run_id, flush=True)
    """
)


def test_journal_survives_a_sigkilled_writer(tmp_path):
    """Every run the writer reported complete is complete; the one it was on is redone."""
    path = tmp_path / "journal.jsonl"
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    reported = [child.stdout.readline().strip() for _ in range(50)]
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=30)
    reported += child.stdout.read().split()

    records = Journal(path).records()
    assert child.returncode == -signal.SIGKILL
    assert all(records[run_id].state == "complete" for run_id in reported)
    unfinished = [r for r in records.values() if r.state != "complete"]
    assert len(unfinished) <= 1
    assert all(r.state == "incomplete" and r.reason == INTERRUPTED for r in unfinished)
    with Journal.open_writer(path) as journal:  # the kernel released the dead writer's lock
        next_id = f"run-{len(records) - len(unfinished)}"
        assert journal.start(next_id) == (2 if unfinished else 1)


def test_archive_folder_start_resume_and_set_aside(tmp_path, plan):
    root = tmp_path / "archive"
    folder = start_folder(root, QUICK, plan.as_json(), "# parameters\n")
    assert open_folder(root).planned_run_ids() == [run.run_id for run in plan.runs]
    assert folder.campaign_path.read_bytes() == QUICK.read_bytes()
    with pytest.raises(ArchiveError, match="--resume"):
        start_folder(root, QUICK, plan.as_json(), "")
    changed = tmp_path / "changed.toml"
    changed.write_text(QUICK.read_text().replace("record_s = 2.0", "record_s = 3.0"))
    with pytest.raises(ArchiveError, match="differs"):
        resume_folder(root, changed)
    assert resume_folder(root, QUICK) == folder

    run_id = plan.runs[0].run_id
    partial = folder.root / f"{run_id}.h5.partial"
    partial.write_bytes(b"interrupted")
    (moved,) = folder.set_aside(run_id, attempt=1)
    assert not partial.exists()
    assert moved == folder.root / "superseded" / f"{run_id}-attempt1.h5.partial"
    assert moved.read_bytes() == b"interrupted"
    assert folder.set_aside(plan.runs[1].run_id, attempt=1) == []
    with pytest.raises(ArchiveError, match="not a campaign archive"):
        open_folder(tmp_path)


def test_cli_status_reports_every_state(tmp_path, plan, regen):
    folder = start_folder(tmp_path / "archive", QUICK, plan.as_json(), "")
    ids = [run.run_id for run in plan.runs]
    time_s = np.arange(round(plan.runs[0].record_s * plan.campaign.sample_rate_hz)) / plan.campaign.sample_rate_hz
    write_run(folder.run_path(ids[0]), time_s, {"speed_rad_s": np.ones_like(time_s)}, {"frequency_hz": 1.0},
              kind="sine", sample_rate_hz=plan.campaign.sample_rate_hz, run_id=ids[0], campaign_id="quick")
    with Journal.open_writer(folder.journal_path) as journal:
        journal.start(ids[0])
        journal.finish(ids[0], "complete")
        journal.start(ids[1])
        journal.finish(ids[1], "failed", "interlock: speed_rad_s 220 rad/s > 215 rad/s")
        journal.start(ids[2])
    result = regen("status", str(folder.root), "--json", str(tmp_path / "status.json"))
    assert result.returncode == 0, result.stderr
    runs = json.loads((tmp_path / "status.json").read_text())["runs"]
    assert [r["run_id"] for r in runs] == ids
    assert [r["state"] for r in runs] == ["complete", "failed", "incomplete"] + ["pending"] * (len(ids) - 3)
    assert runs[1]["reason"].startswith("interlock")
    assert runs[2]["reason"] == INTERRUPTED


def test_cli_status_of_a_folder_that_is_no_archive_exits_2(tmp_path, regen):
    result = regen("status", str(tmp_path))
    assert result.returncode == 2
    assert "not a campaign archive" in result.stderr
