"""`regen simulate` and `regen paper-check` through real subprocesses."""

from __future__ import annotations

import json

import pytest

from tests.cli import run_regen


def run(*args, check=True):
    proc = run_regen(*args, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_simulate_writes_json_and_run_file(tmp_path):
    out, js = tmp_path / "run.h5", tmp_path / "run.json"
    proc = run("simulate", "--duration-s", "6", "--load-ohm", "30", "--accumulator-l", "0.16",
               "--set", "j_t_kg_m2=0.03", "--out", str(out), "--json", str(js))
    assert "mean regenerated power" in proc.stdout
    summary = json.loads(js.read_text())
    for key in ("mean_power_w", "efficiency", "mean_p_motor_pa", "mean_speed_rad_s", "peak_force_compression_n",
                "peak_force_extension_n", "eta_v", "energy_balance_error"):
        assert isinstance(summary[key], float), key
    assert summary["conditions"]["load_ohm"] == 30.0
    assert 100 < summary["mean_power_w"] < 400
    from daq.runfile import RunFile

    rf = RunFile(out)
    assert rf.state == "complete"
    assert "j_t_kg_m2" in rf.parameters_toml and "0.03" in rf.parameters_toml
    assert rf.n_samples == 60_001
    assert rf.channel("p_motor_pa").mean() > 20e5


@pytest.mark.parametrize("kind, extra", [("open-circuit", []), ("offline", ["--speed-rpm", "450"]),
                                         ("road", ["--road-class", "B", "--seed", "2"])])
def test_simulate_every_kind(tmp_path, kind, extra):
    js = tmp_path / "s.json"
    run("simulate", "--kind", kind, "--duration-s", "2", *extra, "--json", str(js))
    s = json.loads(js.read_text())
    if kind == "open-circuit":
        assert s["mean_current_a"] == 0.0
    if kind == "offline":
        assert s["mean_current_a"] == pytest.approx(0.9256 * 450 * 0.10472 / 25.6, rel=1e-3)


@pytest.mark.parametrize("args, fragment", [
    (["--set", "k_vv=1"], "did you mean 'k_v'"),
    (["--set", "k_v"], "NAME=VALUE"),
    (["--amplitude-mm", "150"], "amplitude_m"),
    (["--out", "run.csv"], "ends in .h5"),
])
def test_simulate_bad_input_exits_nonzero_with_a_clear_message(tmp_path, args, fragment):
    proc = run("simulate", "--duration-s", "1", *args, check=False)
    assert proc.returncode == 2
    assert fragment in proc.stdout + proc.stderr


def test_paper_check_prints_model_beside_paper(tmp_path):
    js = tmp_path / "check.json"
    proc = run("paper-check", "--json", str(js))
    assert "258.1" in proc.stdout
    rows = json.loads(js.read_text())["rows"]
    by = {r["check"]: r for r in rows}
    assert by["mean power, 20 ohm"]["within_tolerance"]
    assert by["efficiency, 40 ohm"]["within_tolerance"]
    assert by["peak compression force, 0.16 L"]["within_tolerance"]
