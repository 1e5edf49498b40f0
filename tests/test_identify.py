"""Blind check of `regen identify`: a simulated rig with secret parameters (drawn at random
around the paper's) records a small campaign; identification, which sees only the run
files, recovers k_V, k_T and R_in within 2 %, C_v and J_t within 10 %, and the efficiencies
within 1 percentage point, directly and after `regen export` + `regen import`."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from campaign.analysis.identification import identified_parameters, identify_archive
from daq.archive import Archive
from model import load_parameters
from model.comparison.measured_run import longest_clean_stretch
from model.identification import IdentificationError, fit_electrical_grid, reduce_run
from model.identification.statistics import integrated_autocorrelation_time
from tests.blind_archive import build, round_trip, true_mean

TOLERANCE = {"k_v": 0.02, "k_t": 0.02, "r_in_ohm": 0.02, "c_v_nm_s_rad": 0.10, "j_t_kg_m2": 0.10}


@pytest.fixture(scope="session")
def blind(tmp_path_factory):
    return build(tmp_path_factory.getbasetemp() / "blind")


@pytest.fixture(scope="session")
def identified(blind):
    archive, _ = blind
    return identify_archive(archive, load_parameters())


def relative_errors(estimates: dict, truth: dict) -> dict[str, float]:
    return {name: estimates[name] / truth[name] - 1.0 for name in TOLERANCE}


def test_the_identification_sees_no_trace_of_the_truth(blind):
    archive, truth = blind
    runs = list(Archive(archive).runs())
    assert len(runs) == 10
    assert all(run.parameters_toml is None for run in runs)
    paper = load_parameters()
    assert all(abs(truth["parameters"][name] / paper[name] - 1) > 0.005 for name in TOLERANCE)


def test_online_parameters_are_recovered(blind, identified):
    _, truth = blind
    values = {name: e.value for name, e in identified.identification.online.items()}
    errors = relative_errors(values, truth["parameters"])
    print({name: f"{values[name]:.6g} (true {truth['parameters'][name]:.6g}, {100 * err:+.3f} %)"
           for name, err in errors.items()})
    for name, err in errors.items():
        assert abs(err) < TOLERANCE[name], name
    assert abs(values["eta_v_nominal"] - truth["parameters"]["eta_v_nominal"]) < 0.01


def test_offline_generator_agrees_with_the_truth(blind, identified):
    _, truth = blind
    offline = identified.identification.offline
    for name in ("k_v", "k_t", "r_in_ohm"):
        assert offline.value(name) == pytest.approx(truth["parameters"][name], rel=0.02), name
    assert offline.value("c_gen_nm_s_rad") == pytest.approx(truth["parameters"]["c_gen_nm_s_rad"], rel=0.10)
    assert set(offline.runs_used) == {r.run_id for r in identified.records if r.kind == "offline_generator"}


def test_intervals_bracket_their_estimates_and_are_narrower_than_the_tolerance(identified):
    for name, e in identified.identification.online.items():
        lo, hi = e.ci95
        assert lo < e.value < hi, name
        if name in TOLERANCE:
            assert (hi - lo) / 2 < TOLERANCE[name] * abs(e.value) / 4, name


def test_per_run_efficiencies_match_the_simulator(blind, identified):
    _, truth = blind
    runs = identified.identification.runs
    assert {r.run_id for r in runs} == {"sine-11ohm", "sine-40ohm", "sine-20ohm-20mm", "sine-20ohm-032l"}
    for r in runs:
        run = truth["runs"][r.run_id]
        torque = true_mean(run, run["torque_motor_nm"], r.window_s)
        friction = true_mean(run, run["loss_friction_w"], r.window_s) / true_mean(run, run["speed_rad_s"], r.window_s)
        eta_m = (torque - friction) / torque
        eta_cap = true_mean(run, run["power_captured_w"], r.window_s) / true_mean(run, run["power_in_w"], r.window_s)
        assert r.eta_m == pytest.approx(eta_m, abs=0.01), r.run_id
        assert r.eta_cap == pytest.approx(eta_cap, abs=0.01), r.run_id
        assert r.eta_v == pytest.approx(eta_cap / eta_m, abs=0.01), r.run_id


def test_error_surface_has_its_valleys_crossing_at_the_optimum(identified):
    fig = identified.identification.fits["fit_electrical_grid"].figure
    k_v, r_in = fig["optimum"]
    surface = fig["surface_v2"]
    i, j = np.unravel_index(np.argmin(surface), surface.shape)
    assert fig["k_v_grid"][i] == pytest.approx(k_v, abs=0.01)
    assert fig["r_in_grid_ohm"][j] == pytest.approx(r_in, abs=0.2)
    assert set(fig["valleys"]) == {11.0, 20.0, 40.0}
    for valley in fig["valleys"].values():  # each load's best k_V at the optimum's R_in is the optimum's k_V
        assert np.interp(r_in, fig["r_in_grid_ohm"], valley) == pytest.approx(k_v, rel=0.002)
    slopes = [np.polyfit(fig["r_in_grid_ohm"], valley, 1)[0] for valley in fig["valleys"].values()]
    assert max(slopes) / min(slopes) > 1.5  # the valleys cross rather than coincide


def test_rotor_fits_converge_to_one_consistent_set(identified):
    ident = identified.identification
    assert 2 <= ident.rotor_rounds < 20
    friction = ident.fits["fit_viscous_friction_open_circuit"].figure
    low, high = friction["speed_range_rpm"]
    assert 300 < low < high < 2500


@pytest.mark.parametrize("intercept", [True, False])
def test_fig6_draws_the_fitted_line_with_its_intercept(identified, intercept):
    """The line drawn in Fig 6 is the fit's: through the plotted points (no offset left
    between them), at the fitted intercept at zero speed where one was fitted."""
    from campaign.report.identification_figures import friction_line_nm, viscous_friction
    from model.identification.friction import fit_viscous_friction_open_circuit

    params = load_parameters()
    fit = fit_viscous_friction_open_circuit(identified.records, d_m_m3_rev=params["d_m_m3_rev"],
                                            return_gauge_pa=params["return_gauge_pa"], intercept=intercept)
    f = fit.figure
    residual = f["friction_torque_nm"] - friction_line_nm(f, f["speed_rad_s"])
    assert abs(np.mean(residual)) < 0.02 * np.ptp(f["friction_torque_nm"])
    assert friction_line_nm(f, np.zeros(1))[0] == (f["intercept_nm"] if intercept else 0.0)
    assert (f["intercept_nm"] != 0.0) == intercept
    figure = viscous_friction(fit)
    assert figure.png and ("T_0" in figure.caption) == intercept


def test_identified_set_is_a_parameter_file_regen_simulate_accepts(blind, identified, tmp_path, regen):
    archive, truth = blind
    base = load_parameters()
    params = identified_parameters(base, identified)
    path = tmp_path / "identified.toml"
    path.write_text(params.to_toml("identified"))
    loaded = load_parameters(path)
    for name in (*TOLERANCE, "eta_v_nominal", "c_gen_nm_s_rad"):
        assert loaded[name] == params[name]
        assert str(archive) in loaded.parameters[name].source and "95 % CI" in loaded.parameters[name].source
    assert loaded["d_m_m3_rev"] == base["d_m_m3_rev"]
    proc = regen("simulate", "--params", str(path), "--duration-s", "2", "--json", str(tmp_path / "s.json"))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_cli_identify_writes_the_json_and_the_parameter_set(blind, tmp_path, regen):
    archive, truth = blind
    out, js = tmp_path / "params.toml", tmp_path / "identify.json"
    proc = regen("identify", str(archive), "--out", str(out), "--json", str(js))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "fit_electrical_grid" in proc.stdout and "eta_m" in proc.stdout
    doc = json.loads(js.read_text())
    for name in (*TOLERANCE, "eta_v_nominal"):
        lo, hi = doc[name]["ci95"]
        assert lo < doc[name]["value"] < hi
        assert doc[name]["runs_used"]
    errors = relative_errors({name: doc[name]["value"] for name in TOLERANCE}, truth["parameters"])
    assert all(abs(err) < TOLERANCE[name] for name, err in errors.items()), errors
    assert doc["offline"]["k_v"]["value"] == pytest.approx(truth["parameters"]["k_v"], rel=0.02)
    assert doc["offline"]["k_t"]["value"] == pytest.approx(truth["parameters"]["k_t"], rel=0.02)
    assert len(doc["runs_used"]) == 10
    assert [set(r) >= {"run_id", "eta_m", "eta_cap", "eta_v"} for r in doc["runs"]] == [True] * 4
    assert load_parameters(out)["k_v"] == doc["k_v"]["value"]


@pytest.mark.slow  # about 6 s; export and import round trips: test_interchange.py, test_etav.py
def test_identification_after_export_and_import(blind, tmp_path_factory):
    archive, truth = blind
    imported = round_trip(tmp_path_factory.getbasetemp() / "blind", archive)
    result = identify_archive(imported, load_parameters())
    values = {name: e.value for name, e in result.identification.online.items()}
    errors = relative_errors(values, truth["parameters"])
    assert all(abs(err) < TOLERANCE[name] for name, err in errors.items()), errors
    assert abs(values["eta_v_nominal"] - truth["parameters"]["eta_v_nominal"]) < 0.01
    assert result.identification.offline.value("k_t") == pytest.approx(truth["parameters"]["k_t"], rel=0.02)


@pytest.mark.slow
def test_identification_after_csv_export_and_import(blind, tmp_path_factory):
    archive, truth = blind
    imported = round_trip(tmp_path_factory.getbasetemp() / "blind", archive, "csv")
    values = {name: e.value for name, e in identify_archive(imported, load_parameters()).identification.online.items()}
    errors = relative_errors(values, truth["parameters"])
    assert all(abs(err) < TOLERANCE[name] for name, err in errors.items()), errors


def test_an_archive_without_open_circuit_runs_and_one_load_is_refused(blind, tmp_path, regen):
    archive, _ = blind
    partial = tmp_path / "partial"
    partial.mkdir()
    for run_id in ("sine-20ohm-20mm", "sine-20ohm-032l", "offline-300rpm-11ohm"):
        shutil.copy(archive / f"{run_id}.h5", partial)
    proc = regen("identify", str(partial), "--out", str(tmp_path / "p.toml"), "--json", str(tmp_path / "p.json"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    message = " ".join(proc.stderr.split())
    assert "two or more loads" in message and "[20.0] ohm" in message
    assert "add open-circuit runs" in message
    assert "fit_offline_generator" in message and "add offline runs" in message
    assert not (tmp_path / "p.toml").exists() and not (tmp_path / "p.json").exists()


def test_one_load_cannot_separate_k_v_from_r_in():
    t = np.arange(0, 4, 1e-4)
    speed = 100 + 10 * np.sin(2 * np.pi * t)
    voltage = 0.9 * speed * 20 / 25.6
    record = reduce_run("one-load", "sine", 1e4, {"speed_rad_s": speed, "voltage_v": voltage}, load_ohm=20.0,
                        frequency_hz=1.0, amplitude_m=0.025)
    with pytest.raises(IdentificationError, match="two or more loads"):
        fit_electrical_grid([record], l_in_h=0.015)


def test_electrical_grid_on_synthetic_runs_finds_the_exact_values():
    t = np.arange(0, 4, 1e-4)
    records = []
    for load in (11.0, 40.0):
        speed = 100 + 30 * np.sin(2 * np.pi * t) ** 2
        current = 0.93 * speed / (6.2 + load)  # steady Eq 29: at 1 Hz the inductance is negligible
        records.append(reduce_run(f"r{load:g}", "sine", 1e4, {"speed_rad_s": speed, "voltage_v": load * current},
                                  load_ohm=load, frequency_hz=1.0, amplitude_m=0.025))
    fit = fit_electrical_grid(records, l_in_h=1e-5)
    assert fit.value("k_v") == pytest.approx(0.93, rel=1e-4)
    assert fit.value("r_in_ohm") == pytest.approx(6.2, rel=1e-3)


def test_autocorrelation_time_of_an_ar1_series():
    rng = np.random.default_rng(3)
    phi, n = 0.9, 200_000
    noise = rng.normal(size=n)
    x = np.empty(n)
    x[0] = noise[0]
    for i in range(1, n):
        x[i] = phi * x[i - 1] + noise[i]
    assert integrated_autocorrelation_time(x) == pytest.approx((1 + phi) / (1 - phi), rel=0.15)
    assert integrated_autocorrelation_time(noise) == pytest.approx(1.0, abs=0.1)


def test_longest_clean_stretch_skips_gaps_and_dropouts():
    seq = np.r_[np.arange(0, 100), np.arange(150, 400)]
    values = np.ones(seq.size)
    values[200] = np.nan  # seq 250
    assert longest_clean_stretch(seq, {"speed_rad_s": values}) == (201, 350)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_other_secret_rigs_are_recovered_too(seed, tmp_path_factory):
    archive, truth = build(tmp_path_factory.getbasetemp() / f"blind-{seed}", seed)
    ident = identify_archive(archive, load_parameters()).identification
    values = {name: e.value for name, e in ident.online.items()}
    errors = relative_errors(values, truth["parameters"])
    assert all(abs(err) < TOLERANCE[name] for name, err in errors.items()), errors
    assert abs(values["eta_v_nominal"] - truth["parameters"]["eta_v_nominal"]) < 0.01
