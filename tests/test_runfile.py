"""Run files: what is written reads back exactly, gaps stay gaps, and a killed writer
leaves a readable file marked incomplete (real HDF5 files, real subprocesses)."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np
import pytest

from daq.channels import CHANNEL_NAMES
from daq.runfile import (
    MESSAGE_BYTES,
    TRUNCATION_MARK,
    ChannelInfo,
    RunFile,
    RunWriter,
    TimeGridError,
    sequence_numbers,
    write_run,
)
from tests.runfile_child import GAP_SAMPLES, block_values

REPO = Path(__file__).resolve().parents[1]
CONDITIONS = {"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": None, "accumulator_l": 0.32}
STARTED = datetime(2016, 3, 1, 10, 15, tzinfo=UTC)


def writer(path: Path, **overrides) -> RunWriter:
    options = dict(run_id=path.stem, campaign_id="c1", kind="sine", conditions=CONDITIONS,
                   sample_rate_hz=1000.0, started_utc=STARTED)
    return RunWriter(path, **(options | overrides))


def block(values: np.ndarray) -> dict[str, np.ndarray]:
    return {name: values * (i + 1) for i, name in enumerate(CHANNEL_NAMES)}


class TestWriteRun:
    def test_samples_and_metadata_read_back_exactly(self, tmp_path):
        time_s = 2.0 + np.arange(500) / 1000.0
        channels = {"p_motor_pa": np.sin(time_s) * 1e6, "speed_rad_s": np.cos(time_s)}
        path = write_run(tmp_path / "r1.h5", time_s, channels, CONDITIONS, kind="sine", sample_rate_hz=1000.0,
                         campaign_id="c1", started_utc=STARTED, parameters_toml="[k_v]\nvalue = 1\n",
                         campaign_toml="name = 'x'\n", notes="bench 2")
        run = RunFile(path)
        assert path == tmp_path / "r1.h5" and run.state == "complete"
        assert (run.run_id, run.campaign_id, run.kind, run.notes) == ("r1", "c1", "sine", "bench 2")
        assert run.conditions == CONDITIONS and run.sample_rate_hz == 1000.0
        assert run.started_utc == "2016-03-01T10:15:00.000000Z"
        assert run.parameters_toml == "[k_v]\nvalue = 1\n" and run.campaign_toml == "name = 'x'\n"
        assert run.channel_names == ("p_motor_pa", "speed_rad_s")
        np.testing.assert_array_equal(run.channel("p_motor_pa"), channels["p_motor_pa"])
        np.testing.assert_allclose(run.time_s(), time_s, rtol=0, atol=1e-12)
        assert run.channel_info["p_motor_pa"].unit == "Pa" and run.channel_info["p_motor_pa"].adc_bits == 0
        assert {"regen_version", "git_commit", "python_version", "h5py_version", "hdf5_version"} <= set(run.software)

    def test_channels_keep_the_contract_order(self, tmp_path):
        channels = {"current_a": np.zeros(2), "voltage_v": np.ones(2)}
        path = write_run(tmp_path / "o.h5", np.arange(2.0), channels, CONDITIONS, kind="sine", sample_rate_hz=1.0)
        assert RunFile(path).channel_names == ("voltage_v", "current_a")

    def test_missing_time_stamps_become_gaps_not_samples(self, tmp_path):
        time_s = np.delete(np.arange(100) / 100.0, [10, 11, 12, 50])
        path = write_run(tmp_path / "g.h5", time_s, {"force_n": time_s * 3}, CONDITIONS, kind="sine", sample_rate_hz=100.0)
        run = RunFile(path)
        assert run.n_samples == 96
        assert run.gaps()[["first_missing_seq", "count"]].values.tolist() == [[10, 3], [50, 1]]
        assert 11 not in run.seq() and not np.any(np.isnan(run.channel("force_n")))
        assert run.duration_s == 1.0

    def test_off_grid_time_is_refused_before_any_file_exists(self, tmp_path):
        time_s = np.arange(10) / 100.0
        time_s[4] += 0.003
        with pytest.raises(TimeGridError, match="not on the uniform 100 Hz grid") as caught:
            write_run(tmp_path / "bad.h5", time_s, {"force_n": time_s}, CONDITIONS, kind="sine", sample_rate_hz=100.0)
        assert caught.value.index == 4
        assert list(tmp_path.iterdir()) == []

    def test_channel_outside_the_contract_needs_its_description(self, tmp_path):
        with pytest.raises(ValueError, match="not in daq/channels.py"):
            write_run(tmp_path / "x.h5", np.arange(3.0), {"x_acc_m3": np.zeros(3)}, CONDITIONS, kind="sine", sample_rate_hz=1.0)


def test_sequence_numbers_reject_a_wrong_sample_rate():
    with pytest.raises(TimeGridError, match="steps by 0.002 s"):
        sequence_numbers(np.arange(10) * 0.002, 1000.0)


class TestRunWriter:
    def test_complete_run_appears_under_its_name_only_when_closed(self, tmp_path):
        w = writer(tmp_path / "r.h5")
        w.append(block(np.arange(5.0)))
        assert [p.name for p in tmp_path.iterdir()] == ["r.h5.partial"]
        assert w.close(complete=True) == tmp_path / "r.h5"
        assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]
        run = RunFile(tmp_path / "r.h5")
        assert run.state == "complete" and run.n_samples == 5
        assert run.events()["message"].tolist() == ["recording started", "complete"]

    def test_aborted_run_stays_partial_with_its_reason(self, tmp_path):
        w = writer(tmp_path / "a.h5")
        w.append(block(np.arange(5.0)))
        assert w.close(complete=False, reason="emergency stop") == tmp_path / "a.h5.partial"
        run = RunFile(tmp_path / "a.h5.partial")
        assert (run.state, run.end_reason, run.n_samples) == ("aborted", "emergency stop", 5)
        assert not (tmp_path / "a.h5").exists()

    def test_sequence_jump_and_declared_gap_are_recorded_with_exact_counts(self, tmp_path):
        w = writer(tmp_path / "g.h5")
        w.append(block(np.arange(10.0)))
        w.gap(10, 4, t_s=0.0105)
        w.append(block(np.arange(5.0)))
        w.append(block(np.arange(3.0)), first_seq=w.next_seq + 2)
        w.close(complete=True)
        run = RunFile(tmp_path / "g.h5")
        gaps = run.gaps()
        assert gaps[["first_missing_seq", "count"]].values.tolist() == [[10, 4], [19, 2]]
        assert gaps["t_s"].tolist() == [0.0105, 0.019]
        assert run.seq().tolist() == [*range(10), *range(14, 19), *range(21, 24)]
        assert run.events()["kind"].tolist().count("gap") == 2

    def test_samples_already_recorded_are_never_replaced(self, tmp_path):
        w = writer(tmp_path / "s.h5")
        w.append(block(np.arange(10.0)))
        with pytest.raises(ValueError, match="sequence numbers must increase"):
            w.append(block(np.full(5, -1.0)), first_seq=5)
        with pytest.raises(ValueError, match="call gap\\(\\) before appending"):
            w.gap(3, 2)
        w.close(complete=True)
        np.testing.assert_array_equal(RunFile(tmp_path / "s.h5").channel("displacement_m"), np.arange(10.0))

    @pytest.mark.parametrize("existing", ["r.h5", "r.h5.partial"])
    def test_an_existing_run_file_is_never_overwritten(self, tmp_path, existing):
        (tmp_path / existing).write_bytes(b"recorded")
        with pytest.raises(FileExistsError, match="never overwritten"):
            writer(tmp_path / "r.h5")
        assert (tmp_path / existing).read_bytes() == b"recorded"

    def test_nan_is_a_value_the_sensor_lacked_but_inf_and_missing_channels_are_refused(self, tmp_path):
        w = writer(tmp_path / "n.h5")
        values = block(np.arange(3.0))
        values["p_acc_pa"] = np.array([1.0, np.nan, 3.0])
        w.append(values)
        with pytest.raises(ValueError, match="holds inf"):
            w.append(block(np.array([np.inf])))
        with pytest.raises(ValueError, match=r"missing \['voltage_v'\]"):
            w.append({k: v for k, v in block(np.arange(2.0)).items() if k != "voltage_v"})
        w.close(complete=True)
        run = RunFile(tmp_path / "n.h5")
        assert run.n_samples == 3 and np.isnan(run.channel("p_acc_pa")[1])

    def test_a_long_event_message_is_cut_and_marked(self, tmp_path):
        w = writer(tmp_path / "e.h5")
        w.event("fault", "é" * 400, t_s=0.5, source="actuator")
        with pytest.raises(ValueError, match="short name"):
            w.event("no such kind!", "x", t_s=0.0)
        w.close(complete=True)
        row = RunFile(tmp_path / "e.h5").events().iloc[1]
        assert (row["source"], row["kind"], row["t_s"]) == ("actuator", "fault", 0.5)
        assert row["message"].endswith(TRUNCATION_MARK) and len(row["message"].encode()) <= MESSAGE_BYTES

    def test_a_reader_sees_flushed_samples_and_follows_the_rename(self, tmp_path):
        w = writer(tmp_path / "live.h5")
        w.append(block(np.arange(4.0)))
        w.flush()
        run = RunFile(tmp_path / "live.h5.partial")
        assert (run.state, run.n_samples) == ("incomplete", 4)
        w.append(block(np.arange(4.0, 6.0)))
        w.close(complete=True)
        assert (run.state, run.n_samples, run.path.name) == ("complete", 6, "live.h5")

    def test_calibration_and_quantisation_step_are_stored(self, tmp_path):
        infos = [ChannelInfo.nominal("p_motor_pa", gain=1.02, offset=-3e3)]
        w = writer(tmp_path / "c.h5", channels=infos)
        w.close(complete=True)
        info = RunFile(tmp_path / "c.h5").channel_info["p_motor_pa"]
        assert (info.gain, info.offset, info.adc_bits) == (1.02, -3e3, 14)
        assert math.isclose(info.quantisation_step, 1.02 * (250e5 + 1e5) / 16383)
        with h5py.File(tmp_path / "c.h5", "r") as h5:
            assert math.isclose(h5["channels/p_motor_pa"].attrs["quantisation_step"], info.quantisation_step)


BLOCKS, BLOCK_SAMPLES = 3, 2500
"""Fewer samples than a chunk: only the writer's periodic flush can bring them to the file."""


@pytest.fixture
def recording(tmp_path):
    """A writer subprocess that has appended every block and now idles, never flushing itself."""
    path = tmp_path / "killed.h5"
    child = subprocess.Popen(
        [sys.executable, "-m", "tests.runfile_child", str(path), str(BLOCKS), str(BLOCK_SAMPLES)],
        cwd=REPO, stdout=subprocess.PIPE, text=True,
    )
    for _ in range(BLOCKS):
        assert child.stdout.readline().startswith("appended")
    yield child, tmp_path / "killed.h5.partial"
    child.kill()
    child.wait()


def wait_for_samples(path: Path, n: int, deadline_s: float = 20.0) -> RunFile:
    """Poll a run being written until it holds n samples (the deadline only bounds a failure)."""
    end = time.monotonic() + deadline_s
    while True:
        run = RunFile(path)
        if run.n_samples >= n or time.monotonic() > end:
            return run
        time.sleep(0.05)


def expected_values() -> np.ndarray:
    return np.concatenate([block_values(b, BLOCK_SAMPLES) for b in range(BLOCKS)])


class TestCrash:
    def test_samples_reach_the_file_while_the_writer_runs(self, recording):
        child, partial = recording
        run = wait_for_samples(partial, BLOCKS * BLOCK_SAMPLES)
        assert child.poll() is None
        assert (run.state, run.n_samples) == ("incomplete", BLOCKS * BLOCK_SAMPLES)

    def test_sigkill_leaves_a_readable_file_marked_incomplete(self, recording):
        child, partial = recording
        wait_for_samples(partial, BLOCKS * BLOCK_SAMPLES)
        child.send_signal(signal.SIGKILL)
        assert child.wait() == -signal.SIGKILL
        run = RunFile(partial)
        assert run.state == "incomplete" and not partial.with_name("killed.h5").exists()
        for name in ("p_motor_pa", "speed_rad_s"):
            np.testing.assert_array_equal(run.channel(name), expected_values())
        assert run.gaps()[["first_missing_seq", "count"]].values.tolist() == [[BLOCK_SAMPLES, GAP_SAMPLES]]
        assert run.seq()[-1] == BLOCKS * BLOCK_SAMPLES + GAP_SAMPLES - 1
        assert run.events()["kind"].tolist() == ["run", "gap"]
        with pytest.raises(FileExistsError):
            writer(partial.with_name("killed.h5"))
