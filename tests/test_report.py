"""`regen report`: one self-contained HTML file, the figures as PNG, the metrics as JSON;
each run predicted from its measured displacement. On a small noise-free simulated
archive the true parameters predict every run closely and a wrong set visibly worse."""

from __future__ import annotations

import base64
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from campaign.execution.simulated_run import run_conditions, write_solution
from campaign.report import ReportError, write_report
from campaign.report.archive_comparison import compare_archive
from campaign.report.figure_runs import by_accumulator, by_excitation, by_load
from campaign.report.run_table import nrmse
from daq.channels import CHANNEL_NAMES
from daq.runfile import write_run
from model import Experiment, Hold, Sine, Solution, simulate
from model.comparison.prediction import RTOL
from model.comparison.start import LEAD_IN_CYCLES, lead_in, lead_in_cycles

RATE_HZ = 1000.0
SINE_S = 6.0
SINE_RUNS = [  # run id, load_ohm (None: open circuit), accumulator_l, recorded from (s); all at 1 Hz / 25 mm
    ("sine-20ohm-016l", 20.0, 0.16, 0.0),
    ("sine-40ohm-016l", 40.0, 0.16, 0.0),
    ("sine-20ohm-032l", 20.0, 0.32, 6.0),
    ("open-016l", None, 0.16, 0.0),
]
"""Runs from rest, and one recorded in motion after it settled, as the rig records."""
OFFLINE_RUNS = [(f"offline-{rpm}rpm-{load:g}ohm", rpm, load) for rpm in (300, 600) for load in (20.0, 40.0)]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
WRONG = {"k_v": 1.10, "c_v_nm_s_rad": 1.5, "eta_v_nominal": 0.95}
"""Factors of the wrong parameter set."""


@pytest.fixture(scope="session")
def archive(tmp_path_factory, params) -> Path:
    """Noise-free runs simulated with the paper's parameters: loads 20 and 40 ohm,
    accumulators 0.16 and 0.32 L, open circuit, and offline runs (enough to identify).
    Integrated as tightly as the report predicts, so that a comparison sees the model, not
    the integrator: at simulate()'s default tolerance the open-circuit run's two-cycle
    swing is off the converged one by 3 % NRMSE in speed."""
    folder = tmp_path_factory.mktemp("report") / "archive"
    for run_id, load, acc, start_s in SINE_RUNS:
        kind = "sine" if load else "open_circuit"
        experiment = Experiment(kind, Sine(1.0, 0.025), load, acc, start_s + SINE_S)
        solution = simulate(params, experiment, RATE_HZ, rtol=RTOL)
        write_recorded(folder / f"{run_id}.h5", solution, run_id, start_s)
    for run_id, rpm, load in OFFLINE_RUNS:
        experiment = Experiment("offline_generator", Hold(), load, 0.16, 2.0, drive_speed_rad_s=rpm * np.pi / 30)
        write_solution(folder / f"{run_id}.h5", simulate(params, experiment, RATE_HZ), params, run_id)
    return folder


def write_recorded(path: Path, solution: Solution, run_id: str, start_s: float) -> None:
    """A shock absorber run's measured channels from start_s on, as a recording started then."""
    k = int(round(start_s * solution.sample_rate_hz))
    channels = {n: solution.channels[n][k:] for n in CHANNEL_NAMES if n != "torque_nm"}
    write_run(path, solution.time_s[k:], channels, run_conditions(solution.conditions), kind=solution.conditions["kind"],
              sample_rate_hz=solution.sample_rate_hz, run_id=run_id)


@pytest.fixture(scope="session")
def true_params_file(tmp_path_factory, params) -> Path:
    path = tmp_path_factory.mktemp("params") / "true.toml"
    path.write_text(params.to_toml("the parameters the test archive was simulated with"))
    return path


@pytest.fixture(scope="session")
def wrong_params(params):
    return params.with_values({name: params[name] * f for name, f in WRONG.items()}, origin="deliberately wrong")


@pytest.fixture(scope="session")
def report(archive, tmp_path_factory, regen) -> Path:
    """`regen report ARCHIVE --out DIR`, parameters identified from the archive."""
    out = tmp_path_factory.mktemp("out") / "report"
    proc = regen("report", str(archive), "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.fixture(scope="session")
def true_metrics(archive, true_params_file, tmp_path_factory, regen) -> dict:
    """`regen report ARCHIVE --out DIR --params TRUE`: its metrics.json."""
    out = tmp_path_factory.mktemp("out-true") / "report"
    proc = regen("report", str(archive), "--out", str(out), "--params", str(true_params_file))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads((out / "metrics.json").read_text())


def test_the_report_is_one_self_contained_html_file(report):
    html = (report / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    assert "http://" not in html and "https://" not in html
    assert "<script" not in html and "<link" not in html
    sources = re.findall(r'src="([^"]*)"', html)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    assert "url(" not in html


def test_every_figure_is_written_as_png_and_embedded(report):
    html = (report / "report.html").read_text()
    metrics = json.loads((report / "metrics.json").read_text())
    names = metrics["figures"]
    expected = ["fig05a-error-surface", "fig05b-torque-constant", "fig06-viscous-friction", "fig08a-offline-voltage",
                "fig08b-offline-torque", "fig11-pressure", "fig12-speed", "fig13-voltage", "fig14-power",
                "fig15-loops-by-load", "fig16-17-accumulator", "fig20-loops-by-accumulator", "fig19-eta-v"]
    assert set(f"{n}.png" for n in expected) <= set(names)
    assert sorted(p.name for p in report.glob("*.png")) == sorted(names)
    for name in names:
        png = (report / name).read_bytes()
        assert png.startswith(PNG_MAGIC), name
        assert base64.b64encode(png).decode() in html, name
    assert html.count("<img ") == len(names)


def test_metrics_json_has_a_row_per_compared_run(report):
    metrics = json.loads((report / "metrics.json").read_text())
    runs = {r["run_id"]: r for r in metrics["runs"]}
    assert set(runs) == {run[0] for run in SINE_RUNS}
    for row in runs.values():
        assert {"run_id", "conditions", "nrmse", "mean_power_w", "efficiency", "peak_force_compression_n",
                "peak_force_extension_n"} <= set(row)
        for pair in ("mean_power_w", "efficiency", "peak_force_compression_n", "peak_force_extension_n"):
            assert set(row[pair]) == {"measured", "predicted"}
        assert row["conditions"]["accumulator_l"] in (0.16, 0.32)
    assert runs["sine-20ohm-016l"]["mean_power_w"]["measured"] > 100.0
    assert runs["open-016l"]["mean_power_w"]["measured"] is None
    assert runs["open-016l"]["nrmse"]["current_a"] is None  # no current: nothing to normalise by
    assert "RMS" in metrics["nrmse_definition"] or "sqrt" in metrics["nrmse_definition"]
    assert metrics["identification"]["k_v"]["value"] == pytest.approx(0.9256, rel=0.01)


def test_true_parameters_predict_the_noise_free_runs_closely(true_metrics):
    for row in true_metrics["runs"]:
        values = {ch: v for ch, v in row["nrmse"].items() if v is not None}
        assert {"p_motor_pa", "speed_rad_s", "force_n"} <= set(values)
        assert max(values.values()) < 0.005, (row["run_id"], values)
        assert row["eta_v"]["predicted"] == pytest.approx(row["eta_v"]["measured"], abs=0.005)
        if row["mean_power_w"]["measured"] is not None:
            assert row["mean_power_w"]["predicted"] == pytest.approx(row["mean_power_w"]["measured"], rel=0.01)
            assert row["efficiency"]["predicted"] == pytest.approx(row["efficiency"]["measured"], abs=0.005)
        peak = row["peak_force_compression_n"]
        assert peak["predicted"] == pytest.approx(peak["measured"], rel=0.01)


def test_a_wrong_parameter_set_scores_visibly_worse(archive, true_metrics, wrong_params):
    wrong = {m["run_id"]: m for m in compare_archive(archive, wrong_params).metrics}
    for row in true_metrics["runs"]:
        for channel in ("speed_rad_s", "voltage_v", "p_motor_pa"):
            right, bad = row["nrmse"][channel], wrong[row["run_id"]]["nrmse"][channel]
            assert bad > max(5 * right, 0.05), (row["run_id"], channel, right, bad)


def test_sections_without_their_runs_say_so(archive, true_params_file, tmp_path):
    """One capacity, no open-circuit or offline runs: no accumulator study, no identification."""
    small = tmp_path / "small"
    small.mkdir()
    for run_id in ("sine-20ohm-016l", "sine-40ohm-016l"):
        shutil.copy(archive / f"{run_id}.h5", small / f"{run_id}.h5")
    written = write_report(small, tmp_path / "out", true_params_file)
    html = written.html.read_text()
    assert "Figs 16, 17 and 20 are not drawn" in html
    assert "cannot identify the parameters, so Figs 5a, 5b, 6 and 8 are not drawn" in html
    names = {p.name for p in written.figures}
    assert "fig16-17-accumulator.png" not in names and "fig05a-error-surface.png" not in names
    assert {"fig11-pressure.png", "fig13-voltage.png", "fig15-loops-by-load.png", "fig19-eta-v.png"} <= names


def test_an_archive_that_cannot_be_identified_needs_params(archive, tmp_path, regen):
    small = tmp_path / "small"
    small.mkdir()
    shutil.copy(archive / "sine-20ohm-016l.h5", small / "sine-20ohm-016l.h5")
    out = tmp_path / "out"
    proc = regen("report", str(small), "--out", str(out))
    said = " ".join(proc.stderr.split())
    assert proc.returncode == 2, said
    assert "give a parameter set with --params" in said and "open-circuit runs" in said
    assert not out.exists()


def test_an_archive_without_sine_or_open_circuit_runs_has_nothing_to_report(archive, true_params_file, tmp_path):
    offline = tmp_path / "offline"
    offline.mkdir()
    for run_id, _, _ in OFFLINE_RUNS:
        shutil.copy(archive / f"{run_id}.h5", offline / f"{run_id}.h5")
    with pytest.raises(ReportError, match="no complete sine or open-circuit run"):
        write_report(offline, tmp_path / "out", true_params_file)
    assert not (tmp_path / "out").exists()


def test_nrmse_is_rms_error_over_the_measured_range():
    t = np.linspace(0.0, 1.0, 1001)
    measured = 10.0 + 2.0 * np.sin(2 * np.pi * t)
    assert nrmse(measured, measured, full_scale=100.0) == 0.0
    assert nrmse(measured, measured + 0.4, full_scale=100.0) == pytest.approx(0.4 / 4.0, rel=1e-3)
    assert nrmse(np.full(10, 3.0), np.full(10, 3.5), full_scale=100.0) is None


def test_only_a_record_in_motion_gets_a_lead_in(true_metrics):
    assert lead_in_cycles(1.0) == (0,)
    assert lead_in_cycles(-90.0) == (LEAD_IN_CYCLES, LEAD_IN_CYCLES + 1)
    windows = {row["run_id"]: row["window_s"] for row in true_metrics["runs"]}
    assert windows["sine-20ohm-032l"][0] >= 6.0  # the run's own clock: recorded from 6 s


def test_lead_in_continues_the_phase_of_the_record():
    cycle = 100
    x = np.sin(2 * np.pi * np.arange(1050) / cycle)
    lead = lead_in(x, cycle, 3)
    joined = np.concatenate([lead, x])
    assert lead.size == 3 * cycle
    assert np.max(np.abs(np.diff(joined))) <= np.max(np.abs(np.diff(x))) + 1e-12


class Run:
    def __init__(self, run_id, f, s, load, acc, kind="sine"):
        self.run_id, self.kind = run_id, kind
        self.conditions = {"frequency_hz": f, "amplitude_m": s, "load_ohm": load, "accumulator_l": acc}


def test_figures_show_the_runs_the_paper_chose():
    runs = [Run(f"r{i}", f, s, load, acc) for i, (f, s, load, acc) in enumerate([
        (0.5, 0.025, 11, 0.16), (0.5, 0.025, 20, 0.16), (1.0, 0.020, 11, 0.16),
        (1.0, 0.025, 11, 0.32), (1.0, 0.025, 20, 0.32), (1.0, 0.025, 30, 0.32), (1.0, 0.025, 40, 0.32),
        (1.0, 0.025, 20, 0.16), (1.0, 0.025, 20, 0.50), (1.0, 0.025, 20, 0.75),
    ])] + [Run("open", 1.0, 0.025, None, 0.16, kind="open_circuit")]
    assert [r.run_id for r in by_excitation(runs)] == ["r0", "r2", "r3"]
    assert [r.conditions["load_ohm"] for r in by_load(runs)] == [11, 20, 30, 40]
    assert {r.conditions["accumulator_l"] for r in by_load(runs)} == {0.32}
    assert [r.conditions["accumulator_l"] for r in by_accumulator(runs)] == [0.16, 0.32, 0.50, 0.75]
    assert by_accumulator(runs[:3]) == []
