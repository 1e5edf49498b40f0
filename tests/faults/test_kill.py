"""Killed mid-write: export and import leave nothing that looks complete, the next run
cleans their staging up and works; status and --resume re-record a damaged run."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from campaign.execution.folder import CampaignFolder
from tests.faults.corpus import RESUME, ROOT, archive, campaign_archive, sine_run

SEED = 12


def kill_while_staging(args: list[str], parent: Path, delay_s: float) -> None:
    """Start regen, SIGKILL it `delay_s` after its staging folder appears in `parent`."""
    child = subprocess.Popen([sys.executable, "-m", "campaign.cli", *args], cwd=parent, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 120
    while not list(parent.glob(".regen-staging-*")) and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(delay_s)
    child.send_signal(signal.SIGKILL)
    child.wait()


def big_archive(tmp: Path, runs: int = 6) -> Path:
    root = tmp / "recorded"
    root.mkdir()
    for i in range(runs):
        sine_run(root / f"sine-{i}.h5", n=40_000, load_ohm=10.0 + i)
    return root


@pytest.mark.slow
def test_a_killed_export_leaves_nothing_that_looks_complete_and_a_rerun_works(tmp_path, regen):
    recorded = big_archive(tmp_path)
    out = tmp_path / "out"
    delay_s = float(np.random.default_rng(SEED).uniform(0.0, 0.3))
    kill_while_staging(["export", str(recorded), "--format", "csv", "--out", str(out)], tmp_path, delay_s)
    assert not out.exists() or len(list(out.iterdir())) == 12, "a killed export left part of its runs"
    if out.exists():
        return  # finished before the kill: nothing to clean
    result = regen("export", str(recorded), "--format", "csv", "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list(out.glob("*.csv"))) == 6 and len(list(out.glob("*.json"))) == 6
    assert not list(tmp_path.glob(".regen-staging-*")), "the killed export's staging folder was left behind"


def test_a_killed_import_leaves_no_run_and_its_staging_is_cleaned_up_next_time(tmp_path, regen):
    recorded = big_archive(tmp_path, runs=3)
    exported = tmp_path / "exported"
    assert regen("export", str(recorded), "--format", "csv", "--out", str(exported), cwd=tmp_path).returncode == 0
    target = tmp_path / "archive"
    target.mkdir()
    kill_while_staging(["import", str(exported), "--out", str(target)], target, 0.0)
    published = list(target.glob("*.h5"))
    assert published == [] or len(published) == 3
    if published:
        return
    assert list(target.glob(".regen-staging-*")), "the import was killed while staging"
    result = regen("import", str(exported), "--out", str(target), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list(target.glob("*.h5"))) == 3
    assert not list(target.glob(".regen-staging-*"))


def test_another_run_holding_the_folder_is_refused_before_anything_is_written(tmp_path, regen):
    out = tmp_path / "archive"
    with CampaignFolder(out).locked():
        result = regen("run", str(RESUME), "--out", str(out), "--yes", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert "in use" in result.stderr and "Traceback" not in result.stderr
    assert list(out.iterdir()) == []


@pytest.mark.slow
def test_resume_records_a_damaged_run_again_and_keeps_its_file(tmp_path, regen):
    root, ids = campaign_archive(tmp_path, complete=2)
    damaged = root / f"{ids[0]}.h5"
    damaged.write_bytes(damaged.read_bytes()[:4000])
    damaged_hash = hashlib.sha256(damaged.read_bytes()).hexdigest()
    good_hash = hashlib.sha256((root / f"{ids[1]}.h5").read_bytes()).hexdigest()
    status = regen("status", str(root), cwd=tmp_path)
    assert status.returncode == 0 and "damaged" in status.stdout, status.stdout + status.stderr
    result = regen("run", str(RESUME), "--out", str(root), "--resume", "--yes", cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"{ids[0]} is damaged" in result.stdout
    (kept,) = (root / "superseded").glob(f"{ids[0]}-attempt1*")
    assert hashlib.sha256(kept.read_bytes()).hexdigest() == damaged_hash
    assert hashlib.sha256((root / f"{ids[1]}.h5").read_bytes()).hexdigest() == good_hash
    after = regen("status", str(root), "--json", str(tmp_path / "status.json"), cwd=tmp_path)
    assert after.returncode == 0
    import json

    states = {r["run_id"]: r["state"] for r in json.loads((tmp_path / "status.json").read_text())["runs"]}
    assert set(states.values()) == {"complete"}, states


@pytest.mark.slow
def test_resume_after_an_emptied_journal_sets_the_old_files_aside(tmp_path, regen):
    root, ids = campaign_archive(tmp_path, complete=2)
    before = {hashlib.sha256(p.read_bytes()).hexdigest() for p in root.glob("*.h5")}
    (root / "journal.jsonl").write_bytes(b"")
    result = regen("run", str(RESUME), "--out", str(root), "--resume", "--yes", cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    kept = {hashlib.sha256(p.read_bytes()).hexdigest() for p in (root / "superseded").iterdir()}
    assert before <= kept


def test_archive_scan_names_damaged_files(tmp_path):
    from daq.archive import Archive, DamagedRun

    scanned = list(Archive(archive(tmp_path, truncated=True, noise=True)).scan())
    damaged = {item.name: item.reason for item in scanned if isinstance(item, DamagedRun)}
    assert set(damaged) == {"cut", "noise"}
    assert "truncated file" in damaged["cut"]
