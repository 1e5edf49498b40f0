"""`regen diagnose` through real subprocesses: the JSON of issue 6, the report, the
extended parameter set that `regen simulate` and `regen report` accept, a Dask scheduler,
data that went through `regen export` and `regen import`, and refusals of bad input."""

from __future__ import annotations

import json

import pytest

from model import load_parameters
from tests.diagnose_rig import record_direct, record_through_can, rig_truth
from tests.test_diagnose_hidden import SEED

FINDING_KEYS = {"cause", "balance", "term", "parameters", "ci95", "gain", "alternatives", "separating_measurement",
                "evidence"}


@pytest.fixture(scope="module")
def rectifier_archive(tmp_path_factory):
    """A rig variant with a hidden rectifier drop, recorded straight from the model (the CAN
    path has its own test in test_diagnose_hidden.py)."""
    truth, hidden = rig_truth(SEED, "rectifier_drop")
    return record_direct(tmp_path_factory.mktemp("rectifier") / "archive", truth, seed=SEED), hidden


@pytest.mark.slow
def test_diagnose_names_a_hidden_rectifier_drop_on_a_dask_scheduler_and_writes_everything(tmp_path, rectifier_archive, regen):
    from distributed import LocalCluster

    archive, hidden = rectifier_archive
    js_path, report = tmp_path / "diagnosis.json", tmp_path / "report"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        proc = regen("diagnose", str(archive), "--json", str(js_path), "--report", str(report),
                     "--scheduler", cluster.scheduler_address)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "rectifier_drop" in proc.stdout
    js = json.loads(js_path.read_text())
    assert {"significant", "baseline", "findings", "unexplained", "model_error", "calibration"} <= set(js)
    assert js["summary"].startswith("The calibrated nominal model is ") and "held-out error" in proc.stdout
    assert js["significant"] is True and "Dask scheduler" in js["executor"]
    assert all(FINDING_KEYS <= set(f) for f in js["findings"])
    first = js["findings"][0]
    assert first["cause"] == "rectifier_drop" and first["balance"] == "generator_circuit"
    assert first["parameters"]["rectifier_drop_v"] == pytest.approx(hidden["rectifier_drop_v"], rel=0.2)
    low, high = first["ci95"]["rectifier_drop_v"]
    assert low < first["parameters"]["rectifier_drop_v"] < high
    assert first["gain"]["voltage_v"]["nrmse_after"] <= 0.5 * first["gain"]["voltage_v"]["nrmse_before"]
    assert set(js["baseline"]) >= {"p_motor_pa", "speed_rad_s", "voltage_v"}
    power = js["power_efficiency"]["mean_power_w"]
    assert power["error_after"] < 0.5 * power["error_before"]
    assert js["split"]["condition"] == "load_ohm" and js["split"]["held_out"]

    html = (report / "diagnosis.html").read_text()
    assert html.index("The calibrated nominal model is") < html.index("archive runs")
    assert "data:image/png;base64," in html and "http://" not in html and "<script" not in html
    for name in ("heldout_nrmse", "ranking", "residuals", "cycle_residuals", "conditions", "balances"):
        assert (report / f"{name}.png").stat().st_size > 1000, name

    extended = report / "extended_parameters.toml"
    assert load_parameters(extended)["rectifier_drop_v"] == pytest.approx(first["parameters"]["rectifier_drop_v"])
    sim = regen("simulate", "--params", str(extended), "--duration-s", "2", "--json", str(tmp_path / "s.json"))
    assert sim.returncode == 0, sim.stdout + sim.stderr
    rep = regen("report", str(archive), "--out", str(tmp_path / "validation"), "--params", str(extended))
    assert rep.returncode == 0, rep.stdout + rep.stderr


@pytest.mark.slow
def test_diagnose_is_the_same_on_data_through_export_and_import(tmp_path, rectifier_archive, regen):
    archive, hidden = rectifier_archive
    exported, imported = tmp_path / "exported", tmp_path / "imported"
    assert regen("export", str(archive), "--format", "csv", "--out", str(exported)).returncode == 0
    proc = regen("import", str(exported), "--out", str(imported))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    js_path = tmp_path / "d.json"
    proc = regen("diagnose", str(imported), "--json", str(js_path), "--workers", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    js = json.loads(js_path.read_text())
    first = js["findings"][0]
    assert first["cause"] == "rectifier_drop"
    assert first["parameters"]["rectifier_drop_v"] == pytest.approx(hidden["rectifier_drop_v"], rel=0.2)
    assert first["gain"]["voltage_v"]["nrmse_after"] <= 0.5 * first["gain"]["voltage_v"]["nrmse_before"]
    assert (tmp_path / "d.extended.toml").exists()


@pytest.mark.parametrize("args, fragment", [
    (["--hold-out", "load_ohm=99"], "no run has that level"),
    (["--hold-out", "load_ohm"], "NAME=VALUE"),
    (["--train-fraction", "1.5"], "train_fraction must lie in (0, 1)"),
    pytest.param(["--scheduler", "tcp://127.0.0.1:1"], "no Dask scheduler answers", marks=pytest.mark.slow),
    (["--params", "missing.toml"], "no such parameter file"),
])
def test_diagnose_refuses_bad_input_and_writes_nothing(tmp_path, rectifier_archive, args, fragment, regen):
    archive, _ = rectifier_archive
    js = tmp_path / "d.json"
    proc = regen("diagnose", str(archive), "--json", str(js), *args)
    assert proc.returncode == 2
    assert fragment in " ".join((proc.stdout + proc.stderr).split())
    assert not js.exists() and not (tmp_path / "d.extended.toml").exists()


def test_diagnose_refuses_a_folder_without_runs(tmp_path, regen):
    proc = regen("diagnose", str(tmp_path), "--json", str(tmp_path / "d.json"))
    assert proc.returncode == 2 and "no run the diagnosis can use" in proc.stderr
    proc = regen("diagnose", str(tmp_path / "nope"), "--json", str(tmp_path / "d.json"))
    assert proc.returncode == 2 and "is not a folder" in proc.stderr


@pytest.mark.slow
def test_the_nominal_model_is_identified_on_the_training_runs_only(tmp_path, rectifier_archive):
    from campaign.analysis.calibration import calibrate_nominal
    from daq.archive import Archive

    archive = record_through_can(tmp_path / "identifiable", {}, seed=SEED, identifiable=True)
    training = [r.run_id for r in Archive(archive).runs() if not r.run_id.startswith("sweep-1hz-25mm-40ohm")]
    nominal = calibrate_nominal(archive, training, load_parameters())
    assert "re-identified" in nominal.source and "offline" in nominal.source
    assert "sweep-1hz-25mm-20ohm" in nominal.source and "sweep-1hz-25mm-40ohm" not in nominal.source
    assert nominal.params["k_v"] == pytest.approx(0.9256, rel=0.01)
    assert nominal.params.parameters["k_v"].status == "identified"
    sine_only, _ = rectifier_archive
    fallback = calibrate_nominal(sine_only, [r.run_id for r in Archive(sine_only).runs()], load_parameters())
    assert "as given" in fallback.source and "open-circuit" in fallback.source
    assert fallback.params["k_v"] == load_parameters()["k_v"]
