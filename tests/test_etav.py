"""Blind check of the Fig 18 pipeline (`regen etav`): eta_v measured from the noisy,
quantised displacement and speed of a simulated rig with secret parameters lies within
1 percentage point of the simulator's own Q_m/Q_T, directly and after export + import;
the prediction with the identified parameters lies beside it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from campaign.analysis.identification import (
    etav_archive,
    identified_parameters,
    identify_archive,
    read_records,
)
from daq.archive import Archive
from model import load_parameters
from model.etav import (
    by_accumulator,
    measured_volumetric_efficiency,
    predicted_volumetric_efficiency,
)
from model.identification import reduce_run
from tests.blind_archive import build, round_trip, true_eta_v

FLOW_RUNS = {"sine-11ohm", "sine-40ohm", "sine-20ohm-20mm", "sine-20ohm-032l", "open-20mm", "open-25mm"}


@pytest.fixture(scope="session")
def blind(tmp_path_factory):
    return build(tmp_path_factory.getbasetemp() / "blind")


@pytest.fixture(scope="session")
def identified_params(blind, tmp_path_factory):
    archive, _ = blind
    base = load_parameters()
    params = identified_parameters(base, identify_archive(archive, base))
    path = tmp_path_factory.getbasetemp() / "etav-identified.toml"
    path.write_text(params.to_toml("identified for the etav tests"))
    return path


def geometry(params):
    return {"a_cap_m2": params["a_cap_m2"], "a_rod_m2": params["a_rod_m2"], "d_m_m3_rev": params["d_m_m3_rev"]}


def test_measured_eta_v_matches_the_simulator(blind):
    archive, truth = blind
    params = load_parameters()
    records, _ = read_records(archive, ("displacement_m", "speed_rad_s"), ("sine", "open_circuit"))
    assert {r.run_id for r in records} == FLOW_RUNS
    for r in records:
        measured = measured_volumetric_efficiency(r, **geometry(params))
        true = true_eta_v(truth["runs"][r.run_id], measured.window_s, params["a_cap_m2"], params["a_rod_m2"])
        print(f"{r.run_id}: measured {measured.eta_v:.5f}, simulator {true:.5f}")
        assert measured.eta_v == pytest.approx(true, abs=0.01), r.run_id
        assert measured.per_cycle.size >= 1 and measured.per_cycle.mean() == pytest.approx(measured.eta_v, abs=0.01)


def test_a_plain_finite_difference_of_the_displacement_would_not_do(blind):
    """The reason for the robust derivative: differenced at 10 kHz, one 12 um count is 0.12 m/s."""
    archive, truth = blind
    params = load_parameters()
    run = Archive(archive).run("sine-20ohm-20mm")
    x, speed = run.channel("displacement_m"), run.channel("speed_rad_s")
    raw_velocity = np.gradient(x, 1.0 / run.sample_rate_hz)
    record = reduce_run(run.run_id, "sine", run.sample_rate_hz, {"displacement_m": x, "speed_rad_s": speed},
                        load_ohm=20.0, frequency_hz=1.0, amplitude_m=0.02, accumulator_l=0.16)
    robust = measured_volumetric_efficiency(record, **geometry(params))
    t = run.time_s()
    inside = (t >= robust.window_s[0]) & (t <= robust.window_s[1])
    q_t = np.where(raw_velocity > 0, params["a_cap_m2"] * raw_velocity, -params["a_rod_m2"] * raw_velocity)
    naive = (params["d_m_m3_rev"] * speed[inside] / (2 * np.pi)).mean() / q_t[inside].mean()
    true = true_eta_v(truth["runs"][run.run_id], robust.window_s, params["a_cap_m2"], params["a_rod_m2"])
    assert abs(robust.eta_v - true) < 0.002
    assert true - naive > 0.2  # the noise inflates mean(Q_T)


def test_prediction_with_the_true_parameters_matches_the_simulator(blind):
    _, truth = blind
    params = load_parameters().with_values(truth["parameters"])
    predicted = predicted_volumetric_efficiency(params, frequency_hz=1.0, amplitude_m=0.025, load_ohm=11.0,
                                                accumulator_l=0.16)
    run = truth["runs"]["sine-11ohm"]
    settled = true_eta_v(run, (3.0, 6.0), params["a_cap_m2"], params["a_rod_m2"])
    assert predicted == pytest.approx(settled, abs=0.003)


def test_etav_with_identified_parameters_predicts_what_was_measured(blind, identified_params):
    archive, truth = blind
    rows, groups, skipped = etav_archive(archive, load_parameters(identified_params))
    assert {r["run_id"] for r in rows} == FLOW_RUNS
    assert skipped == []
    for r in rows:
        if r["load_ohm"] is not None:
            assert r["eta_v_predicted"] == pytest.approx(r["eta_v_measured"], abs=0.01), r["run_id"]
    assert [(g["accumulator_l"], g["runs"]) for g in groups] == [(0.16, 3), (0.32, 1)]


def test_by_accumulator_averages_the_loaded_runs_at_each_capacity():
    rows = [
        {"accumulator_l": 0.32, "load_ohm": 20.0, "eta_v_measured": 0.80, "eta_v_predicted": 0.82},
        {"accumulator_l": 0.16, "load_ohm": 20.0, "eta_v_measured": 0.78, "eta_v_predicted": 0.79},
        {"accumulator_l": 0.16, "load_ohm": 40.0, "eta_v_measured": 0.84, "eta_v_predicted": 0.85},
        {"accumulator_l": 0.16, "load_ohm": None, "eta_v_measured": 1.00, "eta_v_predicted": 1.00},
    ]
    assert by_accumulator(rows) == [
        {"accumulator_l": 0.16, "runs": 2, "eta_v_measured": pytest.approx(0.81), "eta_v_predicted": pytest.approx(0.82)},
        {"accumulator_l": 0.32, "runs": 1, "eta_v_measured": 0.80, "eta_v_predicted": 0.82},
    ]


@pytest.mark.slow
def test_cli_etav_after_export_and_import(blind, identified_params, tmp_path_factory, tmp_path, regen):
    archive, truth = blind
    params = load_parameters()
    imported = round_trip(tmp_path_factory.getbasetemp() / "blind", archive)
    js = tmp_path / "etav.json"
    proc = regen("etav", str(imported), "--params", str(identified_params), "--json", str(js))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Fig 19" in proc.stdout
    doc = json.loads(js.read_text())
    assert {r["run_id"] for r in doc["runs"]} == FLOW_RUNS
    for r in doc["runs"]:
        assert set(r) >= {"run_id", "accumulator_l", "eta_v_measured", "eta_v_predicted"}
        true = true_eta_v(truth["runs"][r["run_id"]], tuple(r["window_s"]), params["a_cap_m2"], params["a_rod_m2"])
        assert r["eta_v_measured"] == pytest.approx(true, abs=0.01), r["run_id"]
    assert [g["accumulator_l"] for g in doc["by_accumulator"]] == [0.16, 0.32]


def test_cli_etav_refuses_an_archive_without_shock_absorber_runs(blind, tmp_path, regen):
    archive, _ = blind
    offline_only = tmp_path / "offline"
    offline_only.mkdir()
    (offline_only / "offline-300rpm-11ohm.h5").write_bytes((archive / "offline-300rpm-11ohm.h5").read_bytes())
    proc = regen("etav", str(offline_only))
    assert proc.returncode == 2
    assert "add sine runs" in " ".join(proc.stderr.split())
