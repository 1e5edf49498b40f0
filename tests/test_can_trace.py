"""Raw CAN traces (`regen run --can-trace`, `regen trace decode`): a short campaign on the
simulated rig, read back with python-can's own readers, cantools and asammdf."""

from __future__ import annotations

import hashlib
import json
import logging
import re
from pathlib import Path

import asammdf
import can
import cantools
import numpy as np
import pytest

from daq.can_trace import CanTrace, TraceError, free_part
from daq.codec import SENSOR_DATA, Codec
from daq.runfile import RunFile
from daq.trace_decode import TraceReadError, read_frames, summarize
from tests.sim_rig import simulated_rig

CAMPAIGN = """
name = "trace"
description = "two short runs for the CAN trace tests"
sample_rate_hz = 1000
settle_s = 0.5
record_s = 1.0

[bus]
interface = "virtual"
channel = "regen-trace"

[[blocks]]
name = "sweep"
kind = "sweep"
excitations = [{ frequency_hz = 1.0, amplitude_m = 0.025 }]
load_ohm = [20, 40]
accumulator_l = [0.32]
"""
DBC = Path(__file__).resolve().parents[1] / "daq" / "regen.dbc"


@pytest.fixture(scope="module")
def traced(tmp_path_factory, regen):
    """The campaign run once with a campaign BLF, per-run ASC files and a campaign MF4."""
    root = tmp_path_factory.mktemp("trace")
    (root / "trace.toml").write_text(CAMPAIGN)
    proc = regen("run", root / "trace.toml", "--out", root / "archive", "--yes", "--log-level", "info",
                 "--can-trace", root / "campaign.blf", "--can-trace", root / "run-{run_id}.asc",
                 "--can-trace", root / "campaign.mf4", timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    runs = sorted((RunFile(path) for path in (root / "archive").glob("*.h5")), key=lambda run: run.run_id)
    return root, runs, proc


def frames(path: Path) -> list[can.Message]:
    reader = {".blf": can.BLFReader, ".asc": can.ASCReader}[path.suffix]
    return list(reader(path))


def key(frame: can.Message) -> tuple:
    return frame.arbitration_id, bytes(frame.data), frame.is_rx


def test_every_frame_of_both_traces_decodes_against_the_dbc(traced):
    root, runs, _ = traced
    database = cantools.database.load_file(DBC)
    paths = [root / "campaign.blf", *(root / f"run-{run.run_id}.asc" for run in runs)]
    for path in paths:
        read = frames(path)
        assert len(read) > 1000
        for frame in read:
            message = database.get_message_by_frame_id(frame.arbitration_id)
            assert len(frame.data) == message.length and frame.is_fd and frame.bitrate_switch
            message.decode(bytes(frame.data), decode_choices=False)
        assert {frame.is_rx for frame in read} == {True, False}
        assert np.all(np.diff([frame.timestamp for frame in read]) >= 0)


def test_run_files_name_their_traces_and_count_exactly_the_frames_in_them(traced):
    root, runs, _ = traced
    assert len(runs) == 2
    campaign = [key(frame) for frame in frames(root / "campaign.blf")]
    sensor_id = Codec().sensor.frame_id
    for run in runs:
        per_run = root / f"run-{run.run_id}.asc"
        assert set(run.can_traces) == {root / "campaign.blf", per_run, root / "campaign.mf4"}
        read = frames(per_run)
        assert run.can_frames == {"received": sum(f.is_rx for f in read), "sent": sum(not f.is_rx for f in read)}
        assert len([f for f in read if f.arbitration_id == sensor_id]) * 3 >= run.n_samples
        assert contains_run(campaign, [key(frame) for frame in read])
    assert len(campaign) > sum(sum(run.can_frames.values()) for run in runs)


def contains_run(frames: list[tuple], part: list[tuple]) -> bool:
    """Whether `part` is an unbroken stretch of `frames`."""
    codes: dict[tuple, int] = {}
    whole = np.array([codes.setdefault(frame, len(codes)) for frame in frames])
    stretch = np.array([codes.get(frame, -1) for frame in part])
    starts = np.flatnonzero(whole[: len(whole) - len(stretch) + 1] == stretch[0])
    return any(np.array_equal(whole[start:start + len(stretch)], stretch) for start in starts)


def test_sensor_frames_run_in_sequence_without_gaps(traced):
    root, runs, _ = traced
    codec = Codec()
    for run in runs:
        sensor = [f for f in frames(root / f"run-{run.run_id}.asc") if f.arbitration_id == codec.sensor.frame_id]
        decoded = [codec.database.decode_message(SENSOR_DATA, bytes(f.data)) for f in sensor]
        first = np.array([d["sample_index"] for d in decoded])
        sizes = np.array([d["n_samples"] for d in decoded])
        streams = 1 if run.rest() is None else 2  # the rest window is a stream of its own, before the run's
        starts = np.flatnonzero(first == 0)
        assert starts[0] == 0 and starts.size == streams
        for stream_first, stream_sizes in zip(np.split(first, starts[1:]), np.split(sizes, starts[1:])):
            assert np.array_equal(stream_first[1:], stream_first[:-1] + stream_sizes[:-1])
        summary = summarize(root / f"run-{run.run_id}.asc")
        assert summary.gaps == [] and summary.acquisitions == streams and summary.undecodable == 0
        assert next(m.received for m in summary.messages if m.name == SENSOR_DATA) == len(sensor)


def test_the_mf4_trace_opens_in_asammdf_with_every_frame(traced):
    root, _, _ = traced
    mdf = asammdf.MDF(root / "campaign.mf4")
    ids = mdf.get("CAN_DataFrame.ID").samples
    assert sorted(ids.tolist()) == sorted(frame.arbitration_id for frame in frames(root / "campaign.blf"))


def test_the_can_link_logs_commands_at_info_and_frames_only_at_debug(traced, caplog):
    _, _, proc = traced
    assert "regen.can INFO command (actuator): ACT_COMMAND command=SINE" in proc.stderr
    assert "DEBUG" not in proc.stderr
    caplog.set_level(logging.DEBUG, logger="regen.can")
    with simulated_rig() as (_, rig, _):
        rig.load_bank.set_resistance_ohm(20.0)
    messages = [record.getMessage() for record in caplog.records if record.name == "regen.can"]
    assert any(m.startswith("sent ") and " Tx " in m and "ID:      111" in m for m in messages)
    assert any(m.startswith("received ") for m in messages)


def test_decode_counts_every_message_and_finds_a_dropped_frame(traced, regen, tmp_path):
    root, _, _ = traced
    original = frames(root / "campaign.blf")
    result = regen("trace", "decode", root / "campaign.blf", "--json", tmp_path / "summary.json")
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["frames"] == len(original) and summary["gaps"] == [] and summary["undecodable"] == 0
    for message in summary["messages"]:
        assert message["received"] == sum(f.is_rx for f in original if f.arbitration_id == message["frame_id"])
        assert message["sent"] == sum(not f.is_rx for f in original if f.arbitration_id == message["frame_id"])
    assert 0 < summary["bus_load_unstuffed"] < summary["bus_load_worst_case"]
    assert "SENSOR_DATA sample_index=" in result.stdout

    codec = Codec()
    rng = np.random.default_rng(15)
    sensor = [i for i, f in enumerate(original) if f.arbitration_id == codec.sensor.frame_id]
    heartbeat = [i for i, f in enumerate(original) if f.arbitration_id == codec.frame_id("LB_HEARTBEAT")]
    drop_sensor, drop_heartbeat = int(rng.choice(sensor[5:-5])), int(rng.choice(heartbeat[5:-5]))
    damaged = tmp_path / "damaged.blf"
    with can.Logger(damaged) as writer:
        for i, frame in enumerate(original):
            if i not in (drop_sensor, drop_heartbeat):
                writer.on_message_received(frame)
    lost_index = int(codec.decode(original[drop_sensor]).signals["sample_index"])
    lost_counter = int(codec.decode(original[drop_heartbeat]).signals["counter"])
    found = sorted((g.message, g.expected, g.missing, g.unit) for g in summarize(damaged).gaps)
    assert found == [("LB_HEARTBEAT", lost_counter, 1, "frames"), (SENSOR_DATA, lost_index, 3, "samples")]


def test_a_trace_is_never_overwritten_a_new_part_starts(tmp_path):
    path = tmp_path / "bus.blf"
    first = CanTrace(path)
    first.on_message_received(can.Message(arbitration_id=0x10, data=bytes(8), is_fd=True, timestamp=1.7e9))
    first.stop()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    assert free_part(path) == tmp_path / "bus.part2.blf"
    second = CanTrace(path)
    second.stop()
    assert second.path == tmp_path / "bus.part2.blf" and second.path.exists()
    assert free_part(path) == tmp_path / "bus.part3.blf"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
    assert free_part(tmp_path / "other.asc") == tmp_path / "other.asc"


@pytest.mark.parametrize("name, hint", [("bus.txt", "one of .blf"), ("bus-{run}.blf", "{run_id}"),
                                        ("missing/bus.blf", "does not exist")])
def test_a_bad_trace_name_is_refused(tmp_path, name, hint):
    with pytest.raises(TraceError, match=re.escape(hint)):
        CanTrace(tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_the_cli_refuses_a_bad_trace_name_before_anything_is_written(tmp_path, regen):
    (tmp_path / "trace.toml").write_text(CAMPAIGN)
    proc = regen("run", tmp_path / "trace.toml", "--out", tmp_path / "archive", "--yes",
                 "--can-trace", tmp_path / "bus.blf", "--can-trace", tmp_path / "bus.trc", timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "bus.trc: unknown trace format" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.toml"]


def test_decode_refuses_what_is_not_a_trace(tmp_path, regen):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(TraceReadError, match="give a .blf"):
        list(read_frames(tmp_path / "notes.txt"))
    proc = regen("trace", "decode", tmp_path / "nope.blf", timeout=120)
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
