"""`regen watch` through real subprocesses over run files written as an import would write
them: the JSON of issue 23, a step the watch names, a rig whose oil thins over a 120 s
record beside the same rig unchanged (slow), and refusals of bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from daq.runfile import ChannelInfo, write_run
from model.comparison.measured_run import MeasuredRun
from tests.watch_rig import Change, Recording, record, rig

GOOD = 48
EVENT_KEYS = {"action", "cycle", "onset_cycle", "statistic", "value", "threshold", "channel", "mechanism"}


def write_measured(root: Path, run: MeasuredRun) -> Path:
    """A recorded run as an imported run file (no parameter snapshot: nothing to peek at)."""
    conditions = {**run.conditions(), "source": "import"}
    return write_run(root / f"{run.run_id}.h5", run.time_s, run.channels, conditions, kind=run.kind,
                     sample_rate_hz=run.sample_rate_hz, run_id=run.run_id,
                     channel_info=[ChannelInfo.nominal(c) for c in run.channels])


@pytest.fixture(scope="module")
def stepped_archive(tmp_path_factory):
    """A run of a rig variant whose rectifier drop steps up by a hidden amount (several times
    its per-cycle noise) at a hidden time after the good cycles (the same rig unchanged is
    the slow test's, below)."""
    rng = np.random.default_rng(2311)
    seed, at_s = int(rng.integers(1, 50)), GOOD + 2.0 + 4.0 * float(rng.random())
    drop = float(rng.uniform(0.05, 0.1))
    root = tmp_path_factory.mktemp("watch") / "archive"
    root.mkdir()
    write_measured(root, record(Recording(seed, GOOD + 10.5, changes=[Change(at_s, {"rectifier_drop_v": drop})]),
                                "stepped"))
    return root, int(np.floor(at_s - 0.05))


def test_watch_names_a_step_and_dates_its_onset(tmp_path, stepped_archive, regen):
    archive, step_cycle = stepped_archive
    out = tmp_path / "watch.json"
    proc = regen("watch", archive, "--json", out, "--good-cycles", str(GOOD))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    js = json.loads(out.read_text())
    assert set(js["runs"]) == {"stepped"} and js["set_aside"] == []
    events = js["runs"]["stepped"]["events"]
    assert events and all(EVENT_KEYS <= set(e) for e in events)
    first = events[0]
    assert first["mechanism"] == "rectifier_drop"
    assert step_cycle <= first["onset_cycle"] <= first["cycle"] <= step_cycle + 5
    assert first["value"] > first["threshold"]
    assert js["warned"] == ["stepped"] or js["stopped"] == ["stepped"]
    assert "stepped: " in proc.stdout


def test_watch_refuses_a_missing_archive_and_writes_nothing(tmp_path, regen):
    out = tmp_path / "watch.json"
    proc = regen("watch", tmp_path / "missing", "--json", out)
    assert proc.returncode == 2 and "is not a folder" in proc.stderr
    assert not out.exists()


@pytest.mark.slow
def test_watch_refuses_a_stop_more_often_than_a_warning(tmp_path, stepped_archive, regen):
    archive, _ = stepped_archive
    out = tmp_path / "watch.json"
    proc = regen("watch", archive, "--json", out, "--warn-hours", "5", "--stop-hours", "1")
    assert proc.returncode == 2 and "warn_hours" in proc.stderr
    assert not out.exists()


def _thinning(seed: int, duration_s: float, fall: float) -> list[Change]:
    """Oil whose viscosity falls by `fall` (a share) steadily over the record: the viscous
    friction C_v (Eq 26) and the hose's loss fall with it, the motor's laminar leakage K_lk
    (Eq 19, through 1 - eta_v) rises as its inverse; one change a second."""
    from model import load_parameters

    nominal = load_parameters()
    base = {name: rig(seed).get(name, float(nominal[name])) for name in ("c_v_nm_s_rad", "sigma_m2_s", "eta_v_nominal")}
    changes = []
    for t in np.arange(1.0, duration_s, 1.0):
        f = 1.0 - fall * t / duration_s
        changes.append(Change(float(t), {"c_v_nm_s_rad": base["c_v_nm_s_rad"] * f,
                                         "sigma_m2_s": base["sigma_m2_s"] * f,
                                         "eta_v_nominal": 1.0 - (1.0 - base["eta_v_nominal"]) / f}))
    return changes


@pytest.mark.slow
def test_watch_over_a_120_s_import_flags_thinning_oil_and_not_the_same_rig_unchanged(tmp_path, regen):
    rng = np.random.default_rng(2312)
    seed, fall = int(rng.integers(1, 50)), float(rng.uniform(0.1, 0.3))
    archive = tmp_path / "archive"
    archive.mkdir()
    write_measured(archive, record(Recording(seed, 120.0), "unchanged"))
    write_measured(archive, record(Recording(seed, 120.0, changes=_thinning(seed, 120.0, fall)), "thinning"))
    out = tmp_path / "watch.json"
    proc = regen("watch", archive, "--json", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    js = json.loads(out.read_text())
    assert js["runs"]["unchanged"]["events"] == []
    assert js["runs"]["thinning"]["events"]


def test_a_campaign_files_watch_table_is_read_and_a_stop_more_often_than_a_warning_refused(tmp_path):
    from campaign.planning.spec import CampaignError, WatchConfig, load_campaign

    base = (Path(__file__).parent / "campaigns" / "resume.toml").read_text()
    good = tmp_path / "watched.toml"
    good.write_text(base + "\n[watch]\ngood_cycles = 80\nstop_hours = 20.0\n")
    assert load_campaign(good).watch == WatchConfig(enabled=True, good_cycles=80, warn_hours=1.0, stop_hours=20.0)
    assert load_campaign(Path(__file__).parent / "campaigns" / "resume.toml").watch.enabled is False
    bad = tmp_path / "bad.toml"
    bad.write_text(base + "\n[watch]\nwarn_hours = 5.0\nstop_hours = 1.0\n")
    with pytest.raises(CampaignError, match="watch.stop_hours"):
        load_campaign(bad)
