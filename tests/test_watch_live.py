"""`regen run --watch` on the simulated rig over python-can's virtual bus (slow): the watch
runs beside the acquisition, its events go into the run file, and a stop ends the run the
way an interlock does (rig safe, file kept marked aborted, journal failed, exit code 4)."""

from __future__ import annotations

import json

import pytest

from daq.runfile import RunFile

CAMPAIGN = """\
name = "watched"
description = "one sine run watched against the model"
sample_rate_hz = 1000
settle_s = {settle_s}
record_s = {record_s}
manual_step_s = 60

[bus]
interface = "virtual"
channel = "regen-watch-{tag}"

[simulated_rig]
noise_counts = 3.0
seed = 5
variant = "random"

[watch]
good_cycles = 40
warn_hours = {warn_hours}
stop_hours = {stop_hours}

[[blocks]]
name = "sine"
kind = "sweep"
excitations = [{{ frequency_hz = 1.0, amplitude_m = 0.025 }}]
load_ohm = [20]
accumulator_l = [0.32]
"""


def _campaign(tmp_path, tag: str, record_s: float, warn_hours: float, stop_hours: float, settle_s: float = 3.0):
    path = tmp_path / f"{tag}.toml"
    path.write_text(CAMPAIGN.format(record_s=record_s, tag=tag, warn_hours=warn_hours, stop_hours=stop_hours,
                                    settle_s=settle_s))
    return path


@pytest.mark.slow
def test_a_watch_set_to_stop_at_once_ends_the_run_as_an_interlock_does(tmp_path, regen):
    """Recorded from the first cycle, the rig still settling: the watch learns the start-up
    as its reference, and the settled rig departs from it. The stop path, end to end."""
    spec = _campaign(tmp_path, "stop", 70.0, 0.1, 1.0, settle_s=0.1)
    archive = tmp_path / "archive"
    proc = regen("run", spec, "--out", archive, "--yes")
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert "watch" in proc.stderr and "the rig is safe" in proc.stderr
    partial = next(archive.rglob("*.h5.partial"))
    run = RunFile(partial)
    assert run.state == "aborted" and "WatchStopped" in run.end_reason
    events = run.events()
    assert "watch_stop" in set(events["kind"])
    stop = json.loads(events[events["kind"] == "watch_stop"]["message"].iloc[0])
    assert {"action", "cycle", "onset_cycle", "statistic", "value", "threshold", "channel", "mechanism"} <= set(stop)
    assert stop["cycle"] >= 40 and stop["value"] > stop["threshold"]
    journal = [json.loads(line) for line in (archive / "journal.jsonl").read_text().splitlines()]
    assert any(j.get("state") == "failed" and j.get("reason", "").startswith("watch:") for j in journal)


@pytest.mark.slow
def test_run_watch_on_a_steady_rig_records_the_run_complete(tmp_path, regen):
    spec = _campaign(tmp_path, "steady", 60.0, 1.0, 10.0)
    archive = tmp_path / "archive"
    proc = regen("run", spec, "--out", archive, "--watch", "--yes")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = RunFile(next(archive.rglob("*.h5")))
    assert run.state == "complete"
    assert "watch_stop" not in set(run.events()["kind"])
