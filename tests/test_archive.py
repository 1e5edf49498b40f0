"""The archive: listing runs with their conditions and state, lazy time-sliced reads,
and a file being written by another process (real HDF5 files, a real subprocess)."""

from __future__ import annotations

import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from daq.archive import Archive
from daq.channels import CHANNEL_NAMES
from daq.runfile import RunFile, RunFileError, RunWriter, write_run
from tests.test_runfile import BLOCK_SAMPLES, BLOCKS, REPO, wait_for_samples

FS_HZ = 100.0


def sine_run(path: Path, load_ohm: float | None, gap_at: int | None = None, campaign_id: str = "a") -> Path:
    time_s = np.arange(200) / FS_HZ
    if gap_at is not None:
        time_s = np.delete(time_s, range(gap_at, gap_at + 5))
    conditions = {"frequency_hz": 1.0, "amplitude_m": 0.02, "load_ohm": load_ohm, "accumulator_l": 0.32}
    channels = {"p_motor_pa": 1e5 + time_s, "speed_rad_s": 10 * time_s}
    return write_run(path, time_s, channels, conditions, kind="sine" if load_ohm else "open_circuit",
                     sample_rate_hz=FS_HZ, campaign_id=campaign_id)


@pytest.fixture
def archive(tmp_path) -> Archive:
    """Two campaigns; one aborted run; a staging folder and a superseded attempt to ignore."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b" / "superseded").mkdir(parents=True)
    (tmp_path / ".regen-staging-x").mkdir()
    sine_run(tmp_path / "a" / "s20.h5", 20.0, gap_at=50)
    sine_run(tmp_path / "a" / "open.h5", None)
    sine_run(tmp_path / "b" / "s20.h5", 20.0, campaign_id="b")
    sine_run(tmp_path / "b" / "superseded" / "s20-attempt1.h5", 20.0, campaign_id="b")
    sine_run(tmp_path / ".regen-staging-x" / "half.h5", 20.0)
    writer = RunWriter(tmp_path / "b" / "stopped.h5", run_id="stopped", campaign_id="b", kind="sine",
                       conditions={"load_ohm": 11.0}, sample_rate_hz=FS_HZ,
                       started_utc=datetime(2016, 3, 1, tzinfo=UTC))
    writer.append({name: np.zeros(3) for name in CHANNEL_NAMES})
    writer.close(complete=False, reason="operator stop")
    return Archive(tmp_path)


def test_table_lists_every_run_with_ids_state_gaps_and_conditions(archive):
    table = archive.table().set_index(["campaign_id", "run_id"])
    assert sorted(table.index) == [("a", "open"), ("a", "s20"), ("b", "s20"), ("b", "stopped")]
    assert table.loc[("a", "s20"), "state"] == "complete" and table.loc[("b", "stopped"), "state"] == "aborted"
    assert table.loc[("a", "s20"), ["n_samples", "n_gaps", "missing_samples"]].tolist() == [195, 1, 5]
    assert table.loc[("a", "s20"), "load_ohm"] == 20.0 and np.isnan(table.loc[("a", "open"), "load_ohm"])
    assert table.loc[("a", "open"), "kind"] == "open_circuit"
    assert table.loc[("a", "s20"), "duration_s"] == 2.0


def test_runs_are_handles_that_hold_no_samples(archive):
    runs = list(archive.runs())
    assert len(runs) == 4
    assert not any(isinstance(value, np.ndarray) for run in runs for value in vars(run).values())


def test_frame_is_indexed_by_time_and_sliced_half_open(archive):
    run = archive.run("s20", campaign_id="a")
    frame = run.frame(["speed_rad_s"], start_s=0.45, stop_s=0.6)
    assert frame.index.name == "time_s" and list(frame.columns) == ["speed_rad_s"]
    expected_s = [0.45, 0.46, 0.47, 0.48, 0.49, 0.55, 0.56, 0.57, 0.58, 0.59]
    np.testing.assert_allclose(frame.index, expected_s, atol=1e-12)
    np.testing.assert_allclose(frame["speed_rad_s"], 10 * np.array(expected_s))
    np.testing.assert_array_equal(run.channel("p_motor_pa", start_s=1.99), [1e5 + 1.99])


def test_run_lookup_names_what_is_ambiguous_or_missing(archive):
    assert archive.run("open").kind == "open_circuit"
    with pytest.raises(ValueError, match="give campaign_id too"):
        archive.run("s20")
    with pytest.raises(KeyError, match="no run 'nope'"):
        archive.run("nope")
    with pytest.raises(KeyError, match="no channel 'torque_nm'"):
        archive.run("open").channel("torque_nm")


def test_a_file_that_is_not_a_run_file_is_named(tmp_path):
    (tmp_path / "foreign.h5").write_bytes(b"not hdf5")
    with pytest.raises(RunFileError, match="foreign.h5"):
        Archive(tmp_path).table()


def test_a_missing_archive_folder_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a folder"):
        Archive(tmp_path / "none")


def test_a_run_being_written_by_another_process_is_listed_and_readable(tmp_path):
    child = subprocess.Popen(
        [sys.executable, "-m", "tests.runfile_child", str(tmp_path / "live.h5"), str(BLOCKS), str(BLOCK_SAMPLES)],
        cwd=REPO, stdout=subprocess.PIPE, text=True,
    )
    try:
        for _ in range(BLOCKS):
            child.stdout.readline()
        wait_for_samples(tmp_path / "live.h5.partial", BLOCKS * BLOCK_SAMPLES)
        row = Archive(tmp_path).table().iloc[0]
        assert (row["run_id"], row["state"], row["n_samples"], row["missing_samples"]) == (
            "killed", "incomplete", BLOCKS * BLOCK_SAMPLES, 7)
        assert RunFile(row["path"]).frame(["force_n"], start_s=0.0, stop_s=0.001)["force_n"].tolist() == list(range(10))
    finally:
        child.kill()
        child.wait()
