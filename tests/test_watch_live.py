"""The live watch (slow): `regen run --watch` on the simulated rig over python-can's
virtual bus records a steady run complete with the watch beside the acquisition; the
live watch fed a changing rig's samples writes its stop into a real run file and raises
it as an interlock."""

from __future__ import annotations

import json

import numpy as np
import pytest

from daq.runfile import RunFile
from tests.watch_rig import watched_campaign


def _campaign(tmp_path, tag: str, record_s: float, warn_hours: float, stop_hours: float, settle_s: float = 3.0):
    """The one-run campaign file."""
    path = tmp_path / f"{tag}.toml"
    path.write_text(watched_campaign("watch", tag, record_s, good_cycles=40, settle_s=settle_s,
                                     warn_hours=warn_hours, stop_hours=stop_hours))
    return path


@pytest.mark.slow
def test_a_stop_from_the_live_watch_is_written_and_raised_as_an_interlock(tmp_path):
    """The live watch fed a recorded rig whose rectifier drop steps by a hidden amount, block
    by block as the executor feeds it, into a real run file: the stop is a watch_stop row
    and WatchStopped, an InterlockTripped (the simulated rig cannot change mid-run, so the
    CAN path's stop is not exercised here)."""
    from campaign.execution.execute import InterlockTripped, WatchStopped, _watch_events
    from campaign.execution.watching import LiveWatch
    from daq.runfile import ChannelInfo, RunWriter
    from model import load_parameters
    from model.watch import Settings
    from tests.watch_rig import Change, Recording, record

    rng = np.random.default_rng(2313)
    at_s, drop = 43.0 + 3.0 * float(rng.random()), float(rng.uniform(0.5, 1.0))
    run = record(Recording(6, 70.5, rate_hz=1000.0, changes=[Change(at_s, {"rectifier_drop_v": drop})]))
    watch = LiveWatch(load_parameters(), "stepped", 1.0, 0.025, 20.0, 0.32, 1000.0, Settings(good_cycles=40))
    infos = [ChannelInfo.nominal(c) for c in run.channels]
    writer = RunWriter(tmp_path / "stepped.h5", run_id="stepped", campaign_id="", kind="sine", started_utc=None,
                       conditions=run.conditions(),
                       sample_rate_hz=1000.0, channels=infos)
    with pytest.raises(WatchStopped) as stopped:
        for first in range(0, run.time_s.size, 100):
            block = {c: v[first:first + 100] for c, v in run.channels.items()}
            writer.append(block, first)
            watch.add(first, block)
            _watch_events(watch, writer, 0.0)
        watch.close()
        _watch_events(watch, writer, 0.0)
    assert isinstance(stopped.value, InterlockTripped) and "rectifier_drop" in str(stopped.value)
    watch.close()
    writer.close(complete=False, reason=f"WatchStopped: {stopped.value}")
    events = RunFile(tmp_path / "stepped.h5.partial").events()
    assert "watch_stop" in set(events["kind"])
    stop = json.loads(events[events["kind"] == "watch_stop"]["message"].iloc[0])
    assert {"action", "cycle", "onset_cycle", "statistic", "value", "threshold", "channel", "mechanism"} <= set(stop)
    assert stop["mechanism"] == "rectifier_drop" and stop["cycle"] >= int(at_s - 0.05)


@pytest.mark.slow
def test_run_watch_on_a_steady_rig_records_the_run_complete(tmp_path, regen):
    spec = _campaign(tmp_path, "steady", 60.0, 1.0, 10.0)
    archive = tmp_path / "archive"
    proc = regen("run", spec, "--out", archive, "--watch", "--yes")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = RunFile(next(archive.rglob("*.h5")))
    assert run.state == "complete"
    assert "watch_stop" not in set(run.events()["kind"])
