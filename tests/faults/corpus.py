"""The corpus of bad inputs and faults (issue 12): each case builds its inputs in a fresh
folder, names the command to run, and says how it must end.

Every case runs the real CLI in a subprocess (a hang is a timeout, a crash a signal);
it must end with its documented exit code, an ``error:`` message on stderr naming what is
wrong (or, for a documented success, the named damaged runs), and no traceback. The
files recorded before the command (``recorded/``) must all still be there, byte for
byte, afterwards (a damaged run set aside to ``superseded/`` keeps its bytes).

``default=True`` marks the one quick case of each class that the default suite runs;
the others run with the slow tests.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from campaign.execution.folder import start_folder
from campaign.execution.journal import Journal
from campaign.planning.plan import expand
from campaign.planning.spec import load_campaign
from daq.runfile import write_run

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "campaigns" / "quick.toml"
RESUME = ROOT / "tests" / "campaigns" / "resume.toml"
FS_HZ = 1000.0
SINE = {"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": 20.0, "accumulator_l": 0.32}


@dataclass(frozen=True)
class Case:
    name: str
    fault_class: str
    build: Callable[[Path], list[str]]
    """Lays out the inputs under the folder given; returns the regen arguments."""
    code: int
    says: tuple[str, ...]
    """Text the output (stderr, or stdout for a success) must contain."""
    default: bool = False
    needs: str = ""
    """"mount": needs root to mount a small tmpfs (skipped otherwise)."""
    env: dict[str, str] = field(default_factory=dict)


def sine_run(path: Path, run_id: str | None = None, n: int = 3000, **conditions: object) -> Path:
    """A complete sine run with plausible samples in every channel a sine run has."""
    time_s = np.arange(n) / FS_HZ
    x = 0.025 * np.sin(2 * np.pi * time_s)
    channels = {"displacement_m": x, "velocity_m_s": np.gradient(x, time_s), "p_motor_pa": 20e5 + 1e5 * x,
                "speed_rad_s": 50 + 100 * x, "voltage_v": 10 + 10 * x, "current_a": 0.5 + 5 * x}
    return write_run(path, time_s, channels, {**SINE, **conditions}, kind="sine", sample_rate_hz=FS_HZ,
                     run_id=run_id or path.name.removesuffix(".h5"), campaign_id="faults")


def archive(tmp: Path, *, truncated: bool = False, noise: bool = False) -> Path:
    """recorded/: two good runs, and a truncated copy and a random-bytes file if asked."""
    root = tmp / "recorded"
    root.mkdir()
    sine_run(root / "sine-20.h5")
    sine_run(root / "sine-40.h5", load_ohm=40.0)
    if truncated:
        data = (root / "sine-20.h5").read_bytes()
        (root / "cut.h5").write_bytes(data[: len(data) // 2])
    if noise:
        (root / "noise.h5").write_bytes(np.random.default_rng(12).bytes(20_000))
    return root


def campaign_archive(tmp: Path, *, complete: int = 2) -> tuple[Path, list[str]]:
    """recorded/: a campaign archive of the resume campaign with `complete` runs recorded."""
    plan = expand(load_campaign(RESUME))
    folder = start_folder(tmp / "recorded", RESUME, plan.as_json(), "")
    with Journal.open_writer(folder.journal_path) as journal:
        for run in plan.runs[:complete]:
            journal.start(run.run_id)
            sine_run(folder.run_path(run.run_id), run.run_id, n=round(run.record_s * FS_HZ))
            journal.finish(run.run_id, "complete")
    return folder.root, [run.run_id for run in plan.runs]


def interchange_source(tmp: Path, **meta: object) -> Path:
    source = tmp / "source"
    source.mkdir()
    (source / "run1.csv").write_text("time_s,displacement_m\n0,0.001\n0.001,0.002\n0.002,0.003\n")
    (source / "run1.json").write_text(json.dumps({"kind": "sine", **SINE, "sample_rate_hz": FS_HZ, **meta}))
    return source


def campaign_file(tmp: Path, **replacements: str) -> Path:
    text = RESUME.read_text()
    for old, new in replacements.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp / "campaign.toml"
    path.write_text(text)
    return path


def small_disk(tmp: Path, size: str = "2m", options: str = "") -> Path:
    """A tmpfs of `size` at tmp/disk (the test unmounts it)."""
    disk = tmp / "disk"
    disk.mkdir()
    result = os.system(f"mount -t tmpfs -o size={size}{options} tmpfs {disk} 2>/dev/null")
    assert result == 0, "mount failed"
    return disk


# --- the builders, one per case ----------------------------------------------------


def _export_truncated(tmp: Path) -> list[str]:
    return ["export", str(archive(tmp, truncated=True)), "--format", "csv", "--out", str(tmp / "out")]


def _analysis_damaged(command: str, *extra: str) -> Callable[[Path], list[str]]:
    def build(tmp: Path) -> list[str]:
        return [command, str(archive(tmp, truncated=True, noise=True)), *extra]
    return build


def _status_damaged(tmp: Path) -> list[str]:
    root, ids = campaign_archive(tmp)
    path = root / f"{ids[0]}.h5"
    path.write_bytes(path.read_bytes()[:5000])
    return ["status", str(root)]


def _status_deleted(tmp: Path) -> list[str]:
    root, ids = campaign_archive(tmp)
    (root / f"{ids[1]}.h5").unlink()
    return ["status", str(root)]


def _journal_missing_key(tmp: Path) -> list[str]:
    root, _ = campaign_archive(tmp)
    lines = (root / "journal.jsonl").read_text().splitlines(keepends=True)
    event = json.loads(lines[0])
    del event["attempt"]
    lines[0] = json.dumps(event) + "\n"
    (root / "journal.jsonl").write_text("".join(lines))
    return ["status", str(root)]


def _plan_truncated(tmp: Path) -> list[str]:
    root, _ = campaign_archive(tmp)
    text = (root / "plan.json").read_text()
    (root / "plan.json").write_text(text[: len(text) // 3])
    return ["status", str(root)]


def _plan_emptied(tmp: Path) -> list[str]:
    root, _ = campaign_archive(tmp)
    (root / "plan.json").write_text("")
    return ["run", str(RESUME), "--out", str(root), "--resume", "--yes"]


def _import_full_disk(tmp: Path) -> list[str]:
    source = tmp / "source"
    source.mkdir()
    n = 40_000
    time_s = np.arange(n) / FS_HZ
    (source / "big.csv").write_text("time_s,p_motor_pa,speed_rad_s\n" + "".join(
        f"{t:.3f},{2e6 + i % 7},{50 + i % 3}\n" for i, t in enumerate(time_s)))
    (source / "big.json").write_text(json.dumps({"kind": "sine", **SINE, "sample_rate_hz": FS_HZ}))
    return ["import", str(source), "--out", str(small_disk(tmp) / "archive")]


def _simulate_full_disk(tmp: Path) -> list[str]:
    return ["simulate", "--duration-s", "30", "--out", str(small_disk(tmp) / "run.h5")]


def _run_full_disk(tmp: Path) -> list[str]:
    return ["run", str(RESUME), "--out", str(small_disk(tmp) / "archive"), "--yes"]


def _import_mm_as_m(tmp: Path) -> list[str]:
    return ["import", str(interchange_source(tmp, amplitude_m=25)), "--out", str(tmp / "archive")]


def _import_column_in_mm(tmp: Path) -> list[str]:
    source = interchange_source(tmp)
    (source / "run1.csv").write_text("time_s,displacement_m\n0,1\n0.001,25\n0.002,3\n")
    return ["import", str(source), "--out", str(tmp / "archive")]


def _plan_rate(rate: str) -> Callable[[Path], list[str]]:
    def build(tmp: Path) -> list[str]:
        return ["plan", str(campaign_file(tmp, **{"sample_rate_hz = 1000": f"sample_rate_hz = {rate}"}))]
    return build


def _plan_over_stroke(tmp: Path) -> list[str]:
    return ["plan", str(campaign_file(tmp, **{"amplitude_m = 0.025": "amplitude_m = 25"}))]


def _folder_as_campaign(tmp: Path) -> list[str]:
    (tmp / "campaigns").mkdir()
    return ["plan", str(tmp / "campaigns")]


def _params_file(text: bytes) -> Callable[[Path], list[str]]:
    def build(tmp: Path) -> list[str]:
        (tmp / "params.toml").write_bytes(text)
        return ["simulate", "--duration-s", "1", "--params", str(tmp / "params.toml")]
    return build


def _out_under_file(tmp: Path) -> list[str]:
    (tmp / "afile").write_text("x")
    return ["simulate", "--duration-s", "1", "--out", str(tmp / "afile" / "run.h5")]


def _out_existing_file(tmp: Path) -> list[str]:
    (tmp / "report").write_text("x")
    return ["report", str(archive(tmp)), "--out", str(tmp / "report")]


def _out_read_only(tmp: Path) -> list[str]:
    disk = small_disk(tmp, options=",ro")
    return ["export", str(archive(tmp)), "--format", "csv", "--out", str(disk / "out")]


def _identify_out_under_file(tmp: Path) -> list[str]:
    (tmp / "afile").write_text("x")
    return ["identify", str(archive(tmp)), "--out", str(tmp / "afile" / "identified.toml")]


def _export_empty(tmp: Path) -> list[str]:
    (tmp / "recorded").mkdir()
    return ["export", str(tmp / "recorded"), "--format", "csv", "--out", str(tmp / "out")]


def _etav_no_speed(tmp: Path) -> list[str]:
    root = tmp / "recorded"
    root.mkdir()
    time_s = np.arange(3000) / FS_HZ
    write_run(root / "nospeed.h5", time_s, {"displacement_m": 0.025 * np.sin(2 * np.pi * time_s)}, SINE,
              kind="sine", sample_rate_hz=FS_HZ, campaign_id="faults")
    return ["etav", str(root)]


def _resume_nothing_recorded(tmp: Path) -> list[str]:
    """The folder a run refused for lack of disk space never made."""
    return ["run", str(RESUME), "--out", str(tmp / "never-made"), "--resume", "--yes"]


def _import_cut_last_line(tmp: Path) -> list[str]:
    """A copy interrupted mid-number: the last line has no line end."""
    source = interchange_source(tmp)
    (source / "run1.csv").write_text("time_s,displacement_m\n0,0.001\n0.001,0.002\n0.002,0.00")
    return ["import", str(source), "--out", str(tmp / "archive")]


def _debug_flag(tmp: Path) -> list[str]:
    return ["--debug", "plan", str(tmp / "missing.toml")]


CASES = (
    # hang: a truncated run file fails at once and is named; the other runs go on
    Case("export-truncated-run", "hang", _export_truncated, 0, ("cut", "damaged", "truncated file"), default=True),
    Case("etav-damaged-runs", "hang", _analysis_damaged("etav"), 0, ("skipped cut: damaged", "skipped noise: damaged")),
    Case("identify-damaged-runs", "hang", _analysis_damaged("identify", "--out", "id.toml"), 2,
         ("skipped cut: damaged", "skipped noise: damaged")),
    Case("report-damaged-runs", "hang", _analysis_damaged("report", "--out", "rep", "--params",
                                                           str(ROOT / "model/parameter_sets/wang2016.toml")), 0,
         ("not compared cut: damaged", "not compared noise: damaged")),
    Case("diagnose-damaged-runs", "hang", _analysis_damaged("diagnose", "--json", "d.json", "--workers", "1"), 0,
         ("set aside cut: damaged", "set aside noise: damaged")),
    # status and resume check run files against the journal
    Case("status-truncated-run", "journal", _status_damaged, 0, ("damaged", "truncated file"), default=True),
    Case("status-deleted-run", "journal", _status_deleted, 0, ("damaged", "is missing")),
    Case("journal-line-missing-key", "journal", _journal_missing_key, 2, ("journal.jsonl:1", "lacks attempt")),
    Case("plan-json-truncated", "journal", _plan_truncated, 2, ("plan.json is damaged", "regen plan")),
    Case("plan-json-emptied-resume", "journal", _plan_emptied, 2, ("plan.json is damaged",)),
    Case("resume-nothing-recorded", "journal", _resume_nothing_recorded, 0,
         ("nothing was recorded in", "starting the campaign", "archive complete")),
    # full disk: a clear message, exit 5, before h5py can crash
    Case("import-full-disk", "disk", _import_full_disk, 5, ("no space left on the archive's disk",), default=True,
         needs="mount"),
    Case("simulate-full-disk", "disk", _simulate_full_disk, 5, ("no space left on the archive's disk",), needs="mount"),
    Case("run-full-disk", "disk", _run_full_disk, 5, ("no space left on the archive's disk", "Nothing was recorded"),
         needs="mount"),
    # wrong values accepted silently
    Case("import-amplitude-in-mm", "values", _import_mm_as_m, 2, ("amplitude_m", "did you mean 25 mm = 0.025 m?"),
         default=True),
    Case("import-column-in-mm", "values", _import_column_in_mm, 2, ("row 2", "displacement_m", "did you mean 25 mm")),
    Case("plan-rate-1e12", "values", _plan_rate("1e12"), 2, ("sample_rate_hz", "from 1 to 10000")),
    Case("plan-rate-0.001", "values", _plan_rate("0.001"), 2, ("sample_rate_hz", "from 1 to 10000")),
    Case("plan-amplitude-over-stroke", "values", _plan_over_stroke, 3,
         ("limits.displacement_max_m", "did you mean 25 mm = 0.025 m?")),
    # tracebacks become messages
    Case("folder-as-campaign", "traceback", _folder_as_campaign, 2, ("is a folder", "campaign TOML file"),
         default=True),
    Case("simulate-rate-0", "traceback", lambda tmp: ["simulate", "--sample-rate-hz", "0"], 2,
         ("--sample-rate-hz 0",)),
    Case("params-not-utf8", "traceback", _params_file(b"\xff\xfe[k_v]\n"), 2, ("not UTF-8",)),
    Case("params-mistyped", "traceback", _params_file(b'[k_v]\nvalue = "abc"\nunit = "V*s/rad"\n'), 2,
         ("k_v", "not a number")),
    Case("params-min-text", "traceback", _params_file(b'[k_v]\nvalue = 0.9\nunit = "V*s/rad"\nmin = "low"\n'), 2,
         ("params.toml: k_v's min = 'low' is not a number", "leave min out")),
    Case("out-under-a-file", "traceback", _out_under_file, 2, ("is a file, not a folder",)),
    Case("out-names-a-file", "traceback", _out_existing_file, 2, ("is a file, not a folder",)),
    Case("out-read-only", "traceback", _out_read_only, 2, ("Read-only file system",), needs="mount"),
    Case("identify-out-under-a-file", "traceback", _identify_out_under_file, 2, ("is a file, not a folder",)),
    Case("debug-flag", "traceback", _debug_flag, 2, ("no such file",)),
    # misleading or silent
    Case("export-empty-archive", "silent", _export_empty, 2, ("no complete run to export", "nothing exported"),
         default=True),
    Case("etav-no-speed", "silent", _etav_no_speed, 2, ("skipped nospeed: no speed_rad_s channel",)),
    Case("import-cut-last-line", "silent", _import_cut_last_line, 0,
         ("warning: ", "run1.csv: line 4 has no line end", "its row was left out", "imported run1: 2 samples")),
)


def unmount(tmp: Path) -> None:
    disk = tmp / "disk"
    if disk.exists():
        os.system(f"umount {disk} 2>/dev/null")
        shutil.rmtree(disk, ignore_errors=True)
