"""The reports as a reader meets them (issue 13): `regen report` names every run file in a
run index and judges the runs against an acceptance file (the verdict follows the file);
`regen identify`, `regen report` and `regen diagnose` show progress bars with a count and
the time remaining, on stderr when ``--json -`` has stdout; report.html and
diagnosis.html, read by headless Chromium, have unique element ids, a label on every
table header cell, and one NRMSE shading, explained on the page."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from campaign.analysis.diagnosis import read_archive
from campaign.report.acceptance import DEFAULT_ACCEPTANCE, AcceptanceError, load_acceptance
from campaign.report.diagnosis import write_report as write_diagnosis_report
from campaign.report.sections import CHANNEL_HEADINGS
from campaign.report.shading import SHADING_RULE, nrmse_cell, shade
from model import load_parameters
from model.diagnosis import Settings, diagnose
from model.executor import SerialExecutor
from tests.cli import ROOT
from tests.cli import run_regen as regen
from tests.test_report import archive, true_params_file  # noqa: F401  (fixtures)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium absent: `make test` installs it (as root)")
BAR = re.compile(r"(?P<stage>[A-Za-z][\w ()]+?)\s+━+\s+(?P<done>\d+)/(?P<total>\d+)\s+elapsed \S+ remaining \S+")


def bars(stderr: str) -> dict[str, tuple[int, int]]:
    """stage -> (done, total) of the progress bars drawn (their last state, off a terminal)."""
    return {m["stage"].strip(): (int(m["done"]), int(m["total"])) for m in BAR.finditer(stderr)}


@pytest.fixture(scope="module")
def report(archive, tmp_path_factory) -> tuple[Path, dict, subprocess.CompletedProcess]:  # noqa: F811
    """`regen report ARCHIVE --out DIR --json -`: the folder, the JSON on stdout, the process."""
    out = tmp_path_factory.mktemp("verdict") / "report"
    proc = regen("report", str(archive), "--out", str(out), "--json", "-")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout), proc


@pytest.mark.slow  # the module's `regen report --json -` takes about 12 s
def test_report_json_alone_on_stdout_and_progress_with_eta_on_stderr(archive, report):  # noqa: F811
    _, doc, proc = report
    files = len(list(archive.glob("*.h5")))
    drawn = bars(proc.stderr)
    assert drawn["reading runs"] == (files, files)
    assert drawn["identifying (Section 4)"] == (5, 5)
    assert drawn["predicting runs"] == (files, files)
    done, total = drawn["drawing figures and tables"]
    assert done == total > 1
    assert doc["verdict"]["overall"] in ("pass", "fail") and "━" not in proc.stdout


@pytest.mark.slow  # the module's `regen report --json -` takes about 12 s
def test_the_run_index_names_every_run_file_offline_runs_included(archive, report):  # noqa: F811
    out, doc, _ = report
    index = doc["run_index"]
    assert sorted(r["file"] for r in index) == sorted(p.name for p in archive.glob("*.h5"))
    assert [r["number"] for r in index] == list(range(1, len(index) + 1))
    offline = [r for r in index if r["kind"] == "offline_generator"]
    assert offline and all(r["identification"].startswith("offline ") for r in offline)
    compared = {m["run_id"] for m in json.loads((out / "metrics.json").read_text())["runs"]}
    assert {r["run_id"] for r in index if r["comparison"].startswith(("pass", "fail"))} == compared


@pytest.mark.slow
def test_the_verdict_follows_the_acceptance_file(archive, true_params_file, tmp_path):  # noqa: F811
    """One run, judged twice: limits above its NRMSE pass; one limit just below it fails, on that channel."""
    single = tmp_path / "archive"
    single.mkdir()
    shutil.copy(archive / "sine-20ohm-016l.h5", single)
    loose = tmp_path / "loose.toml"
    loose.write_text("[nrmse_max]\nforce_n = 0.5\np_motor_pa = 0.5\nspeed_rad_s = 0.5\n")
    first = regen("report", str(single), "--out", str(tmp_path / "a"), "--params", str(true_params_file),
                  "--acceptance", str(loose), "--json", "-")
    assert first.returncode == 0, first.stderr
    passed = json.loads(first.stdout)["verdict"]
    assert passed["overall"] == "pass" and passed["nrmse_max"] == {"force_n": 0.5, "p_motor_pa": 0.5, "speed_rad_s": 0.5}
    assert passed["runs"][0]["channels"] == {"force_n": "pass", "p_motor_pa": "pass", "speed_rad_s": "pass"}
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())["runs"][0]["nrmse"]
    tight = tmp_path / "tight.toml"
    tight.write_text(f"[nrmse_max]\nforce_n = 0.5\np_motor_pa = {0.9 * metrics['p_motor_pa']:.6g}\nspeed_rad_s = 0.5\n")
    second = regen("report", str(single), "--out", str(tmp_path / "b"), "--params", str(true_params_file),
                   "--acceptance", str(tight), "--json", "-")
    assert second.returncode == 0, second.stderr
    failed = json.loads(second.stdout)["verdict"]
    assert failed["overall"] == "fail"
    assert failed["runs"][0] == {"run_id": "sine-20ohm-016l", "verdict": "fail",
                                 "channels": {"force_n": "pass", "p_motor_pa": "fail", "speed_rad_s": "pass"}}
    said = " ".join(second.stderr.split())
    assert "verdict: FAIL: 0 of 1 judged runs" in said and "failing channels: p_motor_pa." in said
    html = (tmp_path / "b" / "report.html").read_text()
    assert nrmse_cell(metrics["p_motor_pa"], mark=" ✗").text in html and 'fail">fail: p_motor_pa</td>' in html


@pytest.mark.parametrize("text, field, fix", [
    ("[nrmse_max]\nforse_n = 0.1\n", "nrmse_max.forse_n", "did you mean 'force_n'?"),
    ("[nrmse_max]\nforce_n = -0.1\n", "nrmse_max.force_n", "write force_n = 0.10"),
    ("[nrmse_max]\nforce_n = '10 %'\n", "nrmse_max.force_n", "write force_n = 0.10"),
    ("[nrmse_max]\nforce_n = true\n", "nrmse_max.force_n", "write force_n = 0.10"),
    ("[nrmse_mx]\nforce_n = 0.1\n", "nrmse_mx", "did you mean 'nrmse_max'?"),
    ("title = 'x'\n", "title", "known: nrmse_max"),
    ("[nrmse_max]\n", "nrmse_max", "add a [nrmse_max] table"),
    ("[nrmse_max\n", "not valid TOML", "fix the line it names"),
])
def test_a_bad_acceptance_file_names_the_field_and_the_fix(tmp_path, text, field, fix):
    path = tmp_path / "acceptance.toml"
    path.write_text(text)
    with pytest.raises(AcceptanceError) as err:
        load_acceptance(path, CHANNEL_HEADINGS)
    assert str(path) in str(err.value) and field in str(err.value) and fix in str(err.value)


def test_regen_report_refuses_a_bad_acceptance_file_before_writing(archive, tmp_path):  # noqa: F811
    bad = tmp_path / "acceptance.toml"
    bad.write_text("[nrmse_max]\nvoltage = 0.1\n")
    proc = regen("report", str(archive), "--out", str(tmp_path / "out"), "--acceptance", str(bad))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "nrmse_max.voltage: not a compared channel" in proc.stderr and "voltage_v" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_shipped_acceptance_file_judges_every_compared_channel():
    assert set(load_acceptance(None, CHANNEL_HEADINGS).nrmse_max) == set(CHANNEL_HEADINGS)
    assert DEFAULT_ACCEPTANCE == ROOT / "campaigns" / "acceptance.toml"


def test_regen_identify_draws_its_progress_on_stderr_under_json_stdout(archive, tmp_path):  # noqa: F811
    proc = regen("identify", str(archive), "--out", str(tmp_path / "id.toml"), "--json", "-")
    assert proc.returncode == 0, proc.stderr
    files = len(list(archive.glob("*.h5")))
    assert bars(proc.stderr) == {"reading runs": (files, files), "identifying (Section 4)": (6, 6)}  # with model form
    assert "k_v" in json.loads(proc.stdout)


class Page(HTMLParser):
    """What the tests read off a page: element ids, header cells, shaded cells, run index rows."""

    def __init__(self, html: str):
        super().__init__()
        self.ids: list[str] = []
        self.headers: list[str] = []
        self.shaded: list[tuple[str, str]] = []
        self.index_rows = 0
        self._cell: tuple[str, str] | None = None
        self._section = ""
        self.feed(html)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.append(attrs["id"])
        if tag == "section":
            self._section = attrs.get("id", "")
        if tag in ("th", "td"):
            self._cell = (tag, attrs.get("class") or "")
            self._text = ""
        if tag == "tr" and self._section == "run-index":
            self.index_rows += 1

    def handle_data(self, data):
        if self._cell:
            self._text += data

    def handle_endtag(self, tag):
        if tag in ("th", "td") and self._cell:
            kind, classes = self._cell
            if kind == "th":
                self.headers.append(self._text.strip())
            elif {"good", "fair", "poor"} & set(classes.split()):
                self.shaded.append((self._text.strip(), next(c for c in classes.split() if c in ("good", "fair", "poor"))))
            self._cell = None


def browser_page(path: Path, profile: Path, screenshot: Path | None = None) -> Page:
    """The page as headless Chromium's DOM has it (and a screenshot to look at)."""
    common = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}"]
    dom = subprocess.run([*common, "--dump-dom", path.as_uri()], capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0 and "</html>" in dom.stdout, dom.stderr
    if screenshot is not None:
        shot = subprocess.run([*common, f"--screenshot={screenshot}", "--window-size=1200,3000", path.as_uri()],
                              capture_output=True, text=True, timeout=120)
        assert shot.returncode == 0 and screenshot.stat().st_size > 10_000, shot.stderr
        if "REGEN_SCREENSHOTS" in os.environ:  # a folder to keep the screenshot in, to look at it
            shutil.copy(screenshot, Path(os.environ["REGEN_SCREENSHOTS"]) / screenshot.name)
    return Page(dom.stdout)


def assert_one_shading(page: Page) -> None:
    """Every shaded cell is an NRMSE shaded by shading.py's rule, the same on both reports."""
    assert page.shaded
    for text, cls in page.shaded:
        assert shade(float(text.split()[0])) == cls, (text, cls)


@needs_chromium
@pytest.mark.slow  # the module's `regen report --json -` takes about 12 s
def test_report_html_in_a_browser_has_unique_ids_labelled_headers_and_the_whole_run_index(archive, report, tmp_path):  # noqa: F811
    out, doc, _ = report
    page = browser_page(out / "report.html", tmp_path / "profile", tmp_path / "report.png")
    assert page.ids and len(page.ids) == len(set(page.ids))
    assert page.headers and all(page.headers), page.headers
    assert page.index_rows == 1 + len(list(archive.glob("*.h5")))  # the header row and one per file
    assert_one_shading(page)
    html = (out / "report.html").read_text()
    assert "Shading and verdict say different things" in html and SHADING_RULE in html
    assert f"Overall: {doc['verdict']['overall'].upper()}" in html


@pytest.fixture(scope="module")
def diagnosis_html(archive, tmp_path_factory) -> Path:  # noqa: F811
    """diagnosis.html of a small diagnosis (one candidate, in this process: the CLI's is the slow test's)."""
    runs, _ = read_archive(archive)
    diagnosis = diagnose(runs, load_parameters(), SerialExecutor(), Settings(mechanisms=("sensor_skew",), max_causes=1))
    out = tmp_path_factory.mktemp("diagnosis")
    return write_diagnosis_report(out, diagnosis, runs, {**diagnosis.to_json(), "set_aside": []}, "the paper's set")


@needs_chromium
@pytest.mark.slow  # its diagnosis (the reference calibrated in full) takes about 15 s
def test_diagnosis_html_in_a_browser_has_unique_ids_labelled_headers_and_the_report_shading(diagnosis_html, tmp_path):
    page = browser_page(diagnosis_html, tmp_path / "profile", tmp_path / "diagnosis.png")
    assert page.ids and len(page.ids) == len(set(page.ids)), sorted(page.ids)
    assert page.headers and all(page.headers), page.headers
    assert_one_shading(page)
    assert SHADING_RULE in diagnosis_html.read_text()


@pytest.mark.slow  # a whole diagnosis through the CLI: about 35 s
def test_regen_diagnose_draws_its_progress_on_stderr_under_json_stdout(archive, tmp_path):  # noqa: F811
    proc = regen("diagnose", str(archive), "--json", "-", "--report", str(tmp_path / "report"), "--workers", "1",
                 "--max-causes", "1", timeout=600)
    assert proc.returncode == 0, proc.stderr
    drawn = bars(proc.stderr)
    files = len(list(archive.glob("*.h5")))
    assert drawn["reading runs"] == (files, files) and drawn["reading runs to calibrate"] == (files, files)
    done, total = drawn["fitting candidate models on this process"]
    assert done == total >= 2
    assert drawn["drawing the report"][0] == drawn["drawing the report"][1]
    assert json.loads(proc.stdout)["summary"]
    page = Page((tmp_path / "report" / "diagnosis.html").read_text())
    assert len(page.ids) == len(set(page.ids)) and all(page.headers)
