"""Run files other tools read: a real h5dump (HDF5 1.10), an older h5py (HDF5 1.14), asammdf,
pandas; a run recorded by `regen run` carries its start, metadata and one clock (issue 13)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import textwrap
from datetime import UTC, datetime, timedelta
from pathlib import Path

import h5py
import numpy as np
import pytest

from daq.runfile import RunFile

CAMPAIGN = """
name = "interop"
description = "one short run with user metadata"
sample_rate_hz = 500
settle_s = 1.0
record_s = 1.0
manual_step_s = 60

[bus]
interface = "virtual"
channel = "regen-interop-test"

[metadata]
operator = "A. Engineer"
dut_serial = "RHSA-0042"
oil_temperature_c = 41.5

[[blocks]]
name = "sweep"
kind = "sweep"
excitations = [{ frequency_hz = 1.0, amplitude_m = 0.025 }]
load_ohm = [20]
accumulator_l = [0.32]
"""

OLD_H5PY_PYTHON = Path(sys.prefix) / "old-h5py" / "bin" / "python"
"""A venv with h5py 3.11 (HDF5 1.14), built once by `make test` (the Makefile's old-h5py target)."""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, regen) -> tuple[Path, datetime, datetime]:
    """A run recorded by `regen run` on the simulated rig, with the wall-clock span of the run."""
    root = tmp_path_factory.mktemp("interop")
    (root / "interop.toml").write_text(CAMPAIGN)
    before = datetime.now(UTC)
    result = regen("run", str(root / "interop.toml"), "--out", str(root / "archive"), "--yes")
    after = datetime.now(UTC)
    assert result.returncode == 0, result.stderr
    (path,) = (root / "archive").glob("*.h5")
    return path, before, after


def test_a_recorded_run_carries_its_start_its_metadata_and_one_clock(recorded):
    path, before, after = recorded
    run = RunFile(path)
    started = datetime.fromisoformat(run.started_utc)
    assert before < started < after
    assert run.t0_s == pytest.approx(1.0)  # the settle time: run time counts from the stream's start
    assert run.metadata == {"operator": "A. Engineer", "dut_serial": "RHSA-0042", "oil_temperature_c": 41.5}
    events = run.events()
    assert len(events) > 5
    for t_s, utc in zip(events["t_s"], events["utc"]):
        offset = datetime.fromisoformat(utc) - started
        assert abs(offset - timedelta(seconds=t_s - run.t0_s)) < timedelta(microseconds=2)


def test_channels_have_a_time_dimension_scale_and_frames_carry_units(recorded):
    path, _, _ = recorded
    run = RunFile(path)
    with h5py.File(path, "r", libver="latest", swmr=True) as h5:
        ds = h5["channels/voltage_v"]
        assert ds.dims[0].label == "time_s"
        scale = ds.dims[0][0]
        assert scale.name == "/time_s" and scale.attrs["unit"] == "s"
        np.testing.assert_array_equal(scale[:], run.time_s())
    frame = run.frame(["voltage_v", "p_motor_pa"])
    assert frame.attrs["units"] == {"time_s": "s", "voltage_v": "V", "p_motor_pa": "Pa"}
    assert frame.attrs["metadata"]["dut_serial"] == "RHSA-0042"


def _h5dump_values(path: Path, dataset: str) -> np.ndarray:
    out = subprocess.run(["h5dump", "-d", dataset, "-y", "-w", "0", "-m", "%.17g", str(path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    body = out.stdout.split("DATA {", 1)[1].split("}", 1)[0]
    return np.array([float(v) for v in re.split(r"[,\s]+", body.strip()) if v])


@pytest.mark.skipif(shutil.which("h5dump") is None,
                    reason="h5dump absent: `make test` installs it (apt-get install hdf5-tools, as root)")
def test_h5dump_reads_every_object_of_a_recorded_run(recorded):
    path, _, _ = recorded
    whole = subprocess.run(["h5dump", "-H", str(path)], capture_output=True, text=True, timeout=60)
    assert whole.returncode == 0, whole.stderr
    assert "error" not in whole.stderr.lower()
    for name in ("/events", "/gaps", "/seq", "/time_s", "/state", "/channels/voltage_v", "/snapshots/campaign_toml"):
        assert f'"{name.rsplit("/", 1)[-1]}"' in whole.stdout, name
    run = RunFile(path)
    np.testing.assert_array_equal(_h5dump_values(path, "/channels/voltage_v"), run.channel("voltage_v"))
    np.testing.assert_array_equal(_h5dump_values(path, "/time_s"), run.time_s())
    events = subprocess.run(["h5dump", "-d", "/events", str(path)], capture_output=True, text=True, timeout=60)
    assert events.returncode == 0 and "recording started" in events.stdout


OLD_READER = textwrap.dedent("""
    import json, sys, h5py
    with h5py.File(sys.argv[1], "r", libver="latest", swmr=True) as h5:
        print(json.dumps({
            "hdf5": h5py.version.hdf5_version,
            "voltage_v": h5["channels/voltage_v"][:].tolist(),
            "events": [m.decode() for m in h5["events"]["message"]],
            "gaps": len(h5["gaps"]),
            "scale": h5["channels/voltage_v"].dims[0][0].name,
            "state": h5["state"][()].decode(),
            "metadata": json.loads(h5.attrs["metadata_json"]),
        }))
""")


@pytest.mark.skipif(not OLD_H5PY_PYTHON.exists(),
                    reason=f"{OLD_H5PY_PYTHON} absent: `make test` builds it (h5py 3.11 with HDF5 1.14)")
def test_an_older_h5py_reads_every_object_of_a_recorded_run(recorded):
    path, _, _ = recorded
    out = subprocess.run([str(OLD_H5PY_PYTHON), "-c", OLD_READER, str(path)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    old = json.loads(out.stdout)
    assert old["hdf5"].startswith("1.14")
    run = RunFile(path)
    np.testing.assert_array_equal(old["voltage_v"], run.channel("voltage_v"))
    assert old["events"] == run.events()["message"].tolist()
    assert (old["gaps"], old["scale"], old["state"]) == (len(run.gaps()), "/time_s", "complete")
    assert old["metadata"] == run.metadata


def test_the_mf4_header_holds_the_runs_start_conditions_and_metadata(recorded, tmp_path, regen):
    from asammdf import MDF

    path, _, _ = recorded
    result = regen("export", str(path), "--format", "mf4", "--out", str(tmp_path / "mf4"))
    assert result.returncode == 0, result.stderr
    run = RunFile(path)
    with MDF(tmp_path / "mf4" / f"{run.run_id}.mf4") as mdf:
        assert mdf.header.start_time == datetime.fromisoformat(run.started_utc)
        comment = mdf.header.comment
    assert 'name="load_ohm">20' in comment and 'name="accumulator_l">0.32' in comment
    assert 'name="dut_serial">RHSA-0042' in comment and 'name="oil_temperature_c">41.5' in comment


PCAN_CAMPAIGN = CAMPAIGN.replace('''[bus]
interface = "virtual"
channel = "regen-interop-test"''', '''[bus]
interface = "pcan"
channel = "PCAN_USBBUS1"
f_clock_hz = 80000000
data_sample_point_pct = 70.0

[bus.options]
auto_reset = true''')


def test_the_documented_bus_settings_plan(tmp_path, regen):
    (tmp_path / "pcan.toml").write_text(PCAN_CAMPAIGN)
    result = regen("plan", str(tmp_path / "pcan.toml"), "--json", str(tmp_path / "plan.json"))
    assert result.returncode == 0, result.stderr
    from campaign.planning.spec import load_campaign
    from daq.bus import bit_timing

    bus = load_campaign(tmp_path / "pcan.toml").bus
    assert bus.options == {"auto_reset": True}
    timing = bit_timing(bus)
    assert (timing.f_clock, timing.nom_bitrate, timing.data_bitrate) == (80_000_000, 1_000_000, 5_000_000)
    assert timing.data_sample_point == pytest.approx(70.0, abs=2.5)


def test_a_clock_no_bit_timing_fits_names_the_field(tmp_path, regen):
    (tmp_path / "bad.toml").write_text(PCAN_CAMPAIGN.replace("f_clock_hz = 80000000", "f_clock_hz = 7"))
    result = regen("plan", str(tmp_path / "bad.toml"))
    assert result.returncode == 2
    assert "bus.f_clock_hz" in result.stderr and "Traceback" not in result.stderr
    assert result.stdout == ""


def test_the_paper_campaign_runs_the_bus_at_the_protocols_rates():
    from campaign.planning.spec import load_campaign

    bus = load_campaign(Path(__file__).parent.parent / "campaigns" / "paper-2016.toml").bus
    assert (bus.bitrate, bus.data_bitrate) == (1_000_000, 5_000_000)
