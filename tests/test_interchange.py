"""Import and export in the interchange form: every format round-trips, bad files are
refused with the file and the row or field named, and nothing is half-imported."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from daq.archive import Archive
from daq.channels import CHANNELS
from daq.interchange import FORMATS, KIND_RULES, InterchangeError, export_runs, import_runs
from daq.runfile import RunFile, RunWriter, write_run
from model.vocabulary import RUN_KINDS

REPO = Path(__file__).resolve().parents[1]
FS_HZ = 1000.0
SINE_CONDITIONS = {"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": 20.0, "accumulator_l": 0.32}
SINE_META = {"kind": "sine", **SINE_CONDITIONS, "sample_rate_hz": FS_HZ}
GOOD_CSV = "time_s,p_motor_pa\n0,1\n0.001,2\n0.002,3\n"


def write_source(folder: Path, name: str, csv_text: str = GOOD_CSV, meta: dict | None = None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.csv").write_text(csv_text)
    (folder / f"{name}.json").write_text(json.dumps(SINE_META if meta is None else meta))


def run_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file()) if folder.exists() else []


def recorded_archive(root: Path) -> Archive:
    """Runs of three kinds, one with gaps, a NaN value and extra conditions; one aborted."""
    root.mkdir()
    time_s = 0.5 + np.delete(np.arange(300), [100, 101, 102, 250]) / FS_HZ
    channels = {c.name: (c.low + c.high) / 2 + (c.high - c.low) / 2 * np.sin(time_s * (i + 1) * 10)
                for i, c in enumerate(CHANNELS)}  # within each sensor's range (import checks it)
    channels["p_acc_pa"][7] = np.nan
    write_run(root / "sine20.h5", time_s, channels, {**SINE_CONDITIONS, "source": "rig", "seed": 3},
              kind="sine", sample_rate_hz=FS_HZ, campaign_id="paper", notes="first try",
              started_utc=datetime(2016, 3, 1, 10, 15, 30, 250000, tzinfo=UTC))
    open_s = np.arange(50) / FS_HZ
    write_run(root / "open1.h5", open_s, {"p_acc_pa": open_s * 1e5, "speed_rad_s": open_s}, kind="open_circuit",
              conditions={"frequency_hz": 2.0, "amplitude_m": 0.01, "load_ohm": None, "accumulator_l": 0.16},
              sample_rate_hz=FS_HZ, campaign_id="paper")
    write_run(root / "offline300.h5", open_s, {"voltage_v": open_s * 3, "current_a": open_s, "torque_nm": -open_s},
              kind="offline_generator", conditions={"load_ohm": 11.0, "drive_speed_rpm": 300.0},
              sample_rate_hz=FS_HZ, campaign_id="paper")
    writer = RunWriter(root / "stopped.h5", run_id="stopped", campaign_id="paper", kind="sine",
                       conditions=SINE_CONDITIONS, sample_rate_hz=FS_HZ, started_utc=None)
    writer.close(complete=False, reason="operator stop")
    return Archive(root)


def same_run(a: RunFile, b: RunFile) -> None:
    for field in ("run_id", "campaign_id", "kind", "sample_rate_hz", "started_utc", "notes", "channel_names"):
        assert getattr(a, field) == getattr(b, field), field
    assert b.conditions == {"drive_speed_rpm": None, "frequency_hz": None, "amplitude_m": None,
                            "accumulator_l": None, **a.conditions}
    np.testing.assert_allclose(a.time_s(), b.time_s(), rtol=0, atol=1e-12)
    for name in a.channel_names:
        np.testing.assert_array_equal(a.channel(name), b.channel(name))
    assert a.gaps()[["first_missing_seq", "count"]].equals(b.gaps()[["first_missing_seq", "count"]])


class RoundTripContract:
    """Every export format: export an archive, import the result, get the same runs back."""

    format: str
    suffix: str

    def test_export_then_import_gives_the_same_runs(self, tmp_path):
        original = recorded_archive(tmp_path / "original")
        written, skipped, _ = export_runs(original.root, tmp_path / "exported", self.format)
        assert sorted(p.name for p in written) == sorted(f"{r}{self.suffix}" for r in ("sine20", "open1", "offline300"))
        assert [run.run_id for run in skipped] == ["stopped"]
        import_runs(tmp_path / "exported", tmp_path / "imported")
        imported = Archive(tmp_path / "imported")
        assert len(imported.paths()) == 3
        for run in imported.runs():
            same_run(original.run(run.run_id), run)
            assert run.state == "complete"

    def test_export_never_replaces_a_file(self, tmp_path):
        original = recorded_archive(tmp_path / "original")
        (tmp_path / "exported").mkdir()
        (tmp_path / "exported" / "open1.json").write_text("mine")
        with pytest.raises(InterchangeError, match="open1.json already exists"):
            export_runs(original.root, tmp_path / "exported", self.format)
        assert [p.name for p in (tmp_path / "exported").iterdir()] == ["open1.json"]


class TestCsvRoundTrip(RoundTripContract):
    format, suffix = "csv", ".csv"


class TestMf4RoundTrip(RoundTripContract):
    format, suffix = "mf4", ".mf4"



def test_every_export_format_has_a_round_trip_contract_and_is_offered_by_the_cli():
    """The registry against the subclasses: a new format cannot ship without its round trip."""
    from campaign.cli.export import ExportFormat

    assert {c.format: c.suffix for c in RoundTripContract.__subclasses__()} == {
        name: f.suffix for name, f in FORMATS.items()}
    assert {f.value for f in ExportFormat} == set(FORMATS)

def test_every_run_kind_has_a_rule():
    assert set(KIND_RULES) == set(RUN_KINDS)


def test_csv_export_is_the_interchange_form(tmp_path):
    export_runs(recorded_archive(tmp_path / "a").root / "open1.h5", tmp_path / "out", "csv")
    lines = (tmp_path / "out" / "open1.csv").read_text().splitlines()
    assert lines[0] == "time_s,p_acc_pa,speed_rad_s" and lines[1] == "0.0,0.0,0.0"
    meta = json.loads((tmp_path / "out" / "open1.json").read_text())
    assert meta["kind"] == "open_circuit" and meta["load_ohm"] is None and meta["sample_rate_hz"] == FS_HZ


def test_names_match_case_insensitively_and_missing_rows_are_gaps(tmp_path):
    write_source(tmp_path / "in", "bench 1", "Time_S,P_MOTOR_PA,Speed_Rad_S\n0,1,10\n0.001,nan,11\n0.004,3,12\n",
                 {**SINE_META, "run_id": "bench1", "started_utc": "2016-03-01T11:15:00+01:00", "notes": "lab B"})
    [path] = import_runs(tmp_path / "in", tmp_path / "arch").paths
    run = RunFile(path)
    assert path == tmp_path / "arch" / "bench1.h5"
    assert (run.run_id, run.campaign_id, run.started_utc, run.notes) == ("bench1", "arch", "2016-03-01T10:15:00.000000Z", "lab B")
    assert run.channel_names == ("p_motor_pa", "speed_rad_s")
    assert run.gaps()[["first_missing_seq", "count"]].values.tolist() == [[2, 2]]
    assert np.isnan(run.channel("p_motor_pa")[1]) and run.conditions["load_ohm"] == 20.0


BAD_CASES = [
    ("kind", GOOD_CSV, {**SINE_META, "kind": "sweep"}, "r.json field 'kind': 'sweep' is not one of"),
    ("typo", GOOD_CSV, {**SINE_META, "frequncy_hz": 1.0}, "field 'frequncy_hz' is not an interchange key: did you mean 'frequency_hz'?"),
    ("no load", GOOD_CSV, {k: v for k, v in SINE_META.items() if k != "load_ohm"}, "field 'load_ohm' is missing"),
    ("load on open", GOOD_CSV, {**SINE_META, "kind": "open_circuit"}, "field 'load_ohm': a open_circuit run has no load_ohm"),
    ("negative", GOOD_CSV, {**SINE_META, "amplitude_m": -0.01}, "field 'amplitude_m': -0.01 must be a positive number"),
    ("offline speed", GOOD_CSV, {**SINE_META, "kind": "offline_generator", "frequency_hz": None, "amplitude_m": None},
     "field 'drive_speed_rpm' is missing"),
    ("rate", GOOD_CSV, {**SINE_META, "sample_rate_hz": "fast"}, "field 'sample_rate_hz': 'fast' must be a positive number"),
    ("utc", GOOD_CSV, {**SINE_META, "started_utc": "2016-03-01 10:00"}, "field 'started_utc': '2016-03-01 10:00' is not a UTC time"),
    ("run id", GOOD_CSV, {**SINE_META, "run_id": "../x"}, "field 'run_id': '../x' must be letters"),
    ("time first", "p_motor_pa,time_s\n1,0\n", SINE_META, "r.csv: the first column must be time_s (found 'p_motor_pa')"),
    ("column", "time_s,p_motr_pa\n0,1\n", SINE_META, "column 'p_motr_pa' is not a channel of daq/channels.py; did you mean 'p_motor_pa'?"),
    ("duplicate", "time_s,p_motor_pa,P_Motor_Pa\n0,1,1\n", SINE_META, "channel 'p_motor_pa' appears more than once"),
    ("only time", "time_s\n0\n", SINE_META, "no channel besides time_s"),
    ("no rows", "time_s,p_motor_pa\n", SINE_META, "no data rows"),
    ("text cell", "time_s,p_motor_pa\n0,1\n0.001,1.2.3\n", SINE_META, "r.csv row 2 (line 3), column 'p_motor_pa': '1.2.3' is not a number"),
    ("empty cell", "time_s,p_motor_pa\n0,1\n0.001,\n", SINE_META, "r.csv row 2 (line 3), column 'p_motor_pa': '' is not a number"),
    ("ragged", "time_s,p_motor_pa\n0,1\n0.001,2,3\n", SINE_META, "Expected 2 fields in line 3, saw 3"),
    ("inf", "time_s,p_motor_pa\n0,1\n0.001,inf\n", SINE_META, "row 2 (line 3), column 'p_motor_pa': inf is not a finite number"),
    ("backwards", "time_s,p_motor_pa\n0,1\n0.002,1\n0.001,1\n", SINE_META, "r.csv row 3 (line 4): time_s 0.001 does not increase"),
    ("off grid", "time_s,p_motor_pa\n0,1\n0.001,1\n0.0025,1\n", SINE_META, "r.csv row 3 (line 4): time_s 0.0025 is not on the uniform 1000 Hz grid"),
    ("wrong rate", "time_s,p_motor_pa\n0,1\n0.002,1\n0.004,1\n", SINE_META, "time_s steps by 0.002 s (500 Hz) but the sample rate is 1000 Hz"),
]


@pytest.mark.parametrize("csv_text, meta, message", [case[1:] for case in BAD_CASES], ids=[case[0] for case in BAD_CASES])
def test_a_bad_file_is_refused_naming_the_file_and_where(tmp_path, csv_text, meta, message):
    write_source(tmp_path / "in", "r", csv_text, meta)
    with pytest.raises(InterchangeError) as caught:
        import_runs(tmp_path / "in", tmp_path / "arch")
    assert any(message in problem and str(tmp_path / "in") in problem for problem in caught.value.problems), caught.value.problems
    assert run_files(tmp_path / "arch") == []


def test_bad_json_syntax_names_line_and_column(tmp_path):
    write_source(tmp_path / "in", "r")
    (tmp_path / "in" / "r.json").write_text('{"kind": "sine",\n "load_ohm" 20}')
    with pytest.raises(InterchangeError, match=r"r.json line 2 column 13: Expecting ':' delimiter"):
        import_runs(tmp_path / "in", tmp_path / "arch")


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    write_source(tmp_path / "in", "r")
    (tmp_path / "in" / "r.csv").write_bytes(b"time_s,p_motor_pa\n0,\xff\xfe\n")
    with pytest.raises(InterchangeError, match=r"r.csv: not UTF-8 text \(byte 20"):
        import_runs(tmp_path / "in", tmp_path / "arch")


def test_one_bad_file_means_nothing_is_imported_and_every_problem_is_listed(tmp_path):
    write_source(tmp_path / "in", "good")
    write_source(tmp_path / "in", "bad1", meta={**SINE_META, "kind": "nope"})
    write_source(tmp_path / "in", "bad2", "time_s,x\n0,1\n")
    (tmp_path / "in" / "lonely.csv").write_text(GOOD_CSV)
    with pytest.raises(InterchangeError) as caught:
        import_runs(tmp_path / "in", tmp_path / "arch")
    problems = "\n".join(caught.value.problems)
    assert "bad1.json field 'kind'" in problems and "bad2.csv: column 'x'" in problems and "no lonely.json beside it" in problems
    assert len(caught.value.problems) == 3
    assert run_files(tmp_path / "arch") == []


def test_a_run_already_in_the_archive_or_twice_in_the_folder_is_refused(tmp_path):
    write_source(tmp_path / "in", "r1")
    import_runs(tmp_path / "in", tmp_path / "arch")
    before = (tmp_path / "arch" / "r1.h5").read_bytes()
    write_source(tmp_path / "in", "r2", meta={**SINE_META, "run_id": "r1"})
    with pytest.raises(InterchangeError) as caught:
        import_runs(tmp_path / "in", tmp_path / "arch")
    assert any("run 'r1' is already in the archive" in p for p in caught.value.problems)
    assert any("run_id 'r1' is also the run of" in p for p in caught.value.problems)
    assert (tmp_path / "arch" / "r1.h5").read_bytes() == before and len(run_files(tmp_path / "arch")) == 1


def test_cli_imports_and_exports_a_folder(tmp_path, regen):
    write_source(tmp_path / "in", "r1", "time_s,p_motor_pa\n0,1\n0.001,2\n0.003,4\n")
    result = regen("import", str(tmp_path / "in"), "--out", str(tmp_path / "arch"))
    assert result.returncode == 0, result.stderr
    assert "imported r1: 3 samples at 1000 Hz, 1 gaps (1 missing samples)" in result.stdout
    result = regen("export", str(tmp_path / "arch"), "--format", "mf4", "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["r1.json", "r1.mf4"]


def test_cli_refuses_a_bad_folder_with_exit_code_2_and_writes_nothing(tmp_path, regen):
    write_source(tmp_path / "in", "good")
    write_source(tmp_path / "in", "bad", "time_s,p_motor_pa\n0,1\n0.001,oops\n")
    result = regen("import", str(tmp_path / "in"), "--out", str(tmp_path / "arch"))
    assert result.returncode == 2
    assert "bad.csv row 2 (line 3), column 'p_motor_pa': 'oops' is not a number" in result.stderr
    assert "nothing imported" in result.stderr
    assert run_files(tmp_path / "arch") == []
