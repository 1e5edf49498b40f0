"""The CLI's conventions through real subprocesses (issue 13): --version, completion, exit
codes in --help, errors on stderr only, --json FILE and --json - on every command with a
result, flags shown as flags, the umask honoured, one vocabulary, lazy heavy imports."""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_interop_files import CAMPAIGN

ROOT = Path(__file__).resolve().parent.parent
COMMANDS = ("simulate", "paper-check", "import", "export", "plan", "status", "run", "demo", "identify", "etav",
            "report", "diagnose")


def test_importing_the_cli_loads_no_heavy_module():
    probe = ("import sys, campaign.cli.app; "
             "print([m for m in ('numpy', 'scipy', 'h5py', 'matplotlib', 'pandas', 'numba', 'model') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"



def test_every_command_lives_in_a_module_named_after_it():
    """`regen import` in campaign/cli/import_.py (a keyword takes a trailing underscore);
    a group's commands in the group's module."""
    import keyword

    from campaign.cli.app import app

    def module(name: str) -> str:
        stem = name.replace("-", "_")
        return f"campaign.cli.{stem}_" if keyword.iskeyword(stem) else f"campaign.cli.{stem}"

    commands = {c.name: c.callback.__module__ for c in app.registered_commands if c.name and c.callback}
    groups = {g.name: {c.callback.__module__ for c in g.typer_instance.registered_commands if c.callback}
              for g in app.registered_groups if g.name and g.typer_instance}
    assert set(COMMANDS) <= set(commands) and "trace" in groups
    assert {name: m for name, m in commands.items() if m != module(name)} == {}
    assert {name: ms for name, ms in groups.items() if ms != {module(name)}} == {}

def test_version_completion_and_exit_codes_in_help(regen):
    from importlib import metadata

    version = regen("--version")
    assert (version.returncode, version.stdout.strip()) == (0, f"regen {metadata.version('regen')}")
    help_text = regen("--help").stdout
    assert "--install-completion" in help_text and "--show-completion" in help_text
    flat = " ".join(help_text.split())
    for code in ("0 done", "2 bad input", "3 refused", "4 the rig", "130 interrupted"):
        assert code in flat, code


@pytest.mark.parametrize("command", COMMANDS)
def test_flags_are_shown_as_flags(command, regen):
    result = regen(command, "--help")
    assert result.returncode == 0, result.stderr
    assert "<bool>" not in result.stdout
    lines = {line.split()[0]: line for line in result.stdout.splitlines() if line.strip().startswith("--")}
    for flag in {"run": ("--resume", "--yes", "--realtime"), "diagnose": ("--identify",)}.get(command, ()):
        assert lines[next(k for k in lines if k.startswith(flag))].split()[1] not in ("BOOLEAN", "<bool>")


BAD_INPUT = [
    ("simulate", "--kind", "nonsense"),
    ("simulate", "--out", "run.txt"),
    ("paper-check", "--params", "/nonexistent.toml"),
    ("import", "/nonexistent", "--out", "/nonexistent-archive"),
    ("export", "/nonexistent", "--format", "csv", "--out", "/nonexistent-out"),
    ("plan", "/nonexistent.toml"),
    ("status", "/nonexistent"),
    ("run", "/nonexistent.toml", "--out", "/nonexistent-archive"),
    ("demo", "--campaign", "/nonexistent.toml", "--out", "/nonexistent-demo"),
    ("identify", "/nonexistent", "--out", "/nonexistent.toml"),
    ("etav", "/nonexistent"),
    ("report", "/nonexistent", "--out", "/nonexistent-report"),
    ("diagnose", "/nonexistent", "--json", "/nonexistent.json"),
]


@pytest.mark.parametrize("args", BAD_INPUT, ids=lambda a: " ".join(a[:2]))
def test_every_command_reports_bad_input_on_stderr_alone(args, regen):
    result = regen(*args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stdout == ""
    assert "error" in result.stderr.lower() and "Traceback" not in result.stderr
    assert not Path("/nonexistent-demo").exists()


@pytest.fixture(scope="module")
def archive(tmp_path_factory, regen) -> tuple[Path, dict]:
    """`regen run --json -` under umask 022: the archive and the JSON it printed."""
    root = tmp_path_factory.mktemp("conventions")
    (root / "c.toml").write_text(CAMPAIGN.replace("regen-interop-test", "regen-conventions-test")
                                 .replace("record_s = 1.0", "record_s = 2.0"))  # the report compares whole cycles
    result = regen("run", str(root / "c.toml"), "--out", str(root / "archive"), "--yes", "--json", "-", umask=0o022)
    assert result.returncode == 0, result.stderr
    return root / "archive", json.loads(result.stdout)


def test_run_json_to_stdout_is_the_archive_status_and_nothing_else(archive, regen):
    path, document = archive
    assert document["counts"] == {"complete": 1}
    assert document["runs"][0]["run_id"] == "sweep-1hz-25mm-20ohm-0.32l-r1"
    status = regen("status", str(path), "--json", "-")
    assert json.loads(status.stdout) == document


def test_export_and_import_give_json_to_stdout(archive, tmp_path, regen):
    path, _ = archive
    exported = regen("export", str(path), "--format", "csv", "--out", str(tmp_path / "csv"), "--json", "-")
    assert exported.returncode == 0, exported.stderr
    (written,) = json.loads(exported.stdout)["exported"]
    assert Path(written).name == "sweep-1hz-25mm-20ohm-0.32l-r1.csv" and Path(written).with_suffix(".json").exists()
    imported = regen("import", str(tmp_path / "csv"), "--out", str(tmp_path / "again"), "--json", "-")
    assert imported.returncode == 0, imported.stderr
    (run,) = json.loads(imported.stdout)["imported"]
    assert run["run_id"] == "sweep-1hz-25mm-20ohm-0.32l-r1" and run["n_samples"] == 1000


def test_json_through_a_link_writes_the_target_and_keeps_the_link(archive, tmp_path, regen):
    path, document = archive
    target = tmp_path / "target.json"
    target.write_text("")
    (tmp_path / "link.json").symlink_to(target)
    result = regen("status", str(path), "--json", str(tmp_path / "link.json"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "link.json").is_symlink()
    assert json.loads(target.read_text()) == document


def _modes(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): stat.S_IMODE(p.stat().st_mode) for p in folder.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_files_written_honour_the_umask(archive, tmp_path, regen):
    path, _ = archive
    report = regen("report", str(path), "--out", str(tmp_path / "report"), "--params",
                   str(ROOT / "model" / "parameter_sets" / "wang2016.toml"), "--json", str(tmp_path / "r.json"),
                   umask=0o022)
    assert report.returncode == 0, report.stderr
    modes = {**_modes(path), **_modes(tmp_path / "report"), "r.json": stat.S_IMODE((tmp_path / "r.json").stat().st_mode)}
    assert {"plan.json", "campaign.toml", "journal.jsonl", "report.html", "metrics.json"} <= {Path(k).name for k in modes}
    assert any(k.endswith(".png") for k in modes) and any(k.endswith(".h5") for k in modes)
    assert {k: m for k, m in modes.items() if m != 0o644} == {}


@pytest.mark.slow
def test_one_vocabulary_for_kinds_and_amplitudes_with_the_old_spellings_accepted(regen):
    common = ("simulate", "--duration-s", "1", "--sample-rate-hz", "200", "--json", "-")
    canonical = regen(*common, "--kind", "offline_generator", "--drive-speed-rpm", "300")
    old = regen(*common, "--kind", "offline", "--speed-rpm", "300")
    assert canonical.returncode == old.returncode == 0, canonical.stderr + old.stderr
    assert json.loads(canonical.stdout) == json.loads(old.stdout)
    assert json.loads(canonical.stdout)["conditions"]["kind"] == "offline_generator"
    metres = regen(*common, "--kind", "open_circuit", "--amplitude-m", "0.02")
    millimetres = regen(*common, "--kind", "open-circuit", "--amplitude-mm", "20")
    assert json.loads(metres.stdout)["conditions"] == json.loads(millimetres.stdout)["conditions"]
    assert json.loads(metres.stdout)["conditions"]["amplitude_m"] == pytest.approx(0.02)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def chromium(url: str, *args: str, profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                           "--disable-component-update", "--disable-sync", "--no-first-run",
                           f"--user-data-dir={profile}", *args, url], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium absent: `make test` installs it (apt-get install chromium, as root)")
def test_the_report_in_a_headless_browser_is_titled_by_the_campaign_with_unique_ids(archive, tmp_path, regen):
    path, _ = archive
    result = regen("report", str(path), "--out", str(tmp_path / "report"), "--params",
                   str(ROOT / "model" / "parameter_sets" / "wang2016.toml"))
    assert result.returncode == 0, result.stderr
    url = (tmp_path / "report" / "report.html").as_uri()
    dom = chromium(url, "--dump-dom", profile=tmp_path / "profile")
    assert dom.returncode == 0, dom.stderr
    assert re.search(r"<title>Validation report: interop</title>", dom.stdout)
    ids = re.findall(r'\sid="([^"]+)"', dom.stdout)
    assert ids and len(ids) == len(set(ids))
    shot = chromium(url, f"--screenshot={tmp_path / 'report.png'}", "--window-size=1200,2400", profile=tmp_path / "profile")
    assert shot.returncode == 0 and (tmp_path / "report.png").stat().st_size > 10_000
    if "REGEN_SCREENSHOTS" in os.environ:  # a folder to keep the screenshot in, to look at it
        shutil.copy(tmp_path / "report.png", Path(os.environ["REGEN_SCREENSHOTS"]) / "report.png")
