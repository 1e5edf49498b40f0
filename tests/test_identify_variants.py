"""Blind identification on random rig variants (tests/variant_archive.py: draw_variant,
scatter on k_V, k_T, R_in, C_v, a hidden Coulomb torque and rectifier drop; recorded
through the simulated run writer, the truth sealed from the code under test).

Tolerances (issue 10): k_V, k_T, R_in within 2 %, C_v and J_t within 10 %, the tank
pressure within 0.2 bar; the hidden Coulomb torque and rectifier drop come back as
evidence, not inside the paper's parameters. The slow test draws ten rigs and counts, per
parameter, how often its 95 % interval covers the truth (at least 8 of 10)."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from campaign.analysis.identification import identify_archive
from model import load_parameters
from tests.cli import run_regen as regen
from tests.variant_archive import build, rig_truth

RELATIVE = {"k_v": 0.02, "k_t": 0.02, "r_in_ohm": 0.02, "c_v_nm_s_rad": 0.10, "j_t_kg_m2": 0.10}
RETURN_PA = 0.2e5
COVERED = (*RELATIVE, "return_gauge_pa")
SLOW_SEEDS = range(101, 111)


def _truth_of(truth: dict[str, float], name: str) -> float:
    return truth[name] if name in truth else load_parameters()[name]


def _errors(online: dict, truth: dict[str, float]) -> dict[str, float]:
    out = {name: online[name]["value"] / _truth_of(truth, name) - 1.0 for name in RELATIVE}
    out["return_gauge_pa"] = online["return_gauge_pa"]["value"] - _truth_of(truth, "return_gauge_pa")
    return out


def _within(errors: dict[str, float]) -> dict[str, bool]:
    return {name: abs(err) <= (RETURN_PA if name == "return_gauge_pa" else RELATIVE[name])
            for name, err in errors.items()}


def _covers(online: dict, truth: dict[str, float]) -> dict[str, bool]:
    return {name: online[name]["ci95"][0] <= _truth_of(truth, name) <= online[name]["ci95"][1] for name in COVERED}


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """A rig drawn at random with a Coulomb torque and a rectifier drop, through the CLI."""
    seed = 1
    truth = rig_truth(seed)
    folder = tmp_path_factory.mktemp("variant-1")
    archive = build(folder, seed, truth)
    out, js = folder / "identified.toml", folder / "identified.json"
    proc = regen("identify", str(archive), "--out", str(out), "--json", str(js))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(js.read_text()), truth, out, proc.stdout


def test_a_random_rig_is_recovered_within_the_tolerances(drawn):
    doc, truth, _, _ = drawn
    errors = _errors(doc, truth)
    assert all(_within(errors).values()), errors


def test_the_hidden_causes_are_evidence_not_absorbed(drawn):
    doc, truth, _, stdout = drawn
    evidence = doc["evidence"]
    assert evidence["coulomb_torque_nm"]["value"] == pytest.approx(truth["coulomb_torque_nm"], rel=0.2)
    assert evidence["rectifier_drop_v"]["value"] == pytest.approx(truth["rectifier_drop_v"], rel=0.05)
    for name in ("coulomb_torque_nm", "rectifier_drop_v"):
        lo, hi = evidence[name]["ci95"]
        assert lo > 0 and lo <= evidence[name]["value"] <= hi
        assert doc["open"][name]["determined"]
    assert "evidence" in stdout and "rectifier" in stdout


def test_the_open_values_say_whether_they_are_determined(drawn):
    doc, _, _, stdout = drawn
    assert set(doc["open"]) >= {"return_gauge_pa", "c_gen_nm_s_rad", "j_t_kg_m2", "eta_v_nominal"}
    assert doc["open"]["return_gauge_pa"]["determined"]
    assert all(isinstance(v["detail"], str) and v["detail"] for v in doc["open"].values())
    assert "does this archive determine them" in " ".join(stdout.split())


def test_the_written_parameter_set_carries_the_tank_pressure(drawn):
    doc, _, out, _ = drawn
    written = load_parameters(out)
    assert written["return_gauge_pa"] == doc["return_gauge_pa"]["value"]
    assert written.parameters["return_gauge_pa"].status == "identified"
    assert written["coulomb_torque_nm"] == 0.0  # evidence is not put into the paper's model


@pytest.mark.slow
def test_an_open_tank_without_generator_drag_ends_on_the_bounds_without_a_traceback(tmp_path):
    """The issue's rig: open tank (0 gauge), no generator drag (C_gen = 0), no hidden cause."""
    seed = 2
    truth = {**rig_truth(seed, mechanisms=()), "return_gauge_pa": 0.0, "c_gen_nm_s_rad": 0.0}
    archive = build(tmp_path, seed, truth)
    out, js = tmp_path / "p.toml", tmp_path / "p.json"
    proc = regen("identify", str(archive), "--out", str(out), "--json", str(js))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    doc = json.loads(js.read_text())
    c_gen = doc["offline"]["c_gen_nm_s_rad"]
    assert c_gen["value"] >= 0.0 and c_gen["ci95"][0] >= 0.0
    assert c_gen["at_bound"] == (c_gen["value"] == 0.0)
    assert all("at_bound" in doc[name] for name in COVERED)
    errors = _errors(doc, truth)
    assert all(_within(errors).values()), errors
    written = load_parameters(out)
    assert written["c_gen_nm_s_rad"] >= 0.0 and written["return_gauge_pa"] >= 0.0


@pytest.mark.slow
def test_intervals_cover_the_truth_over_ten_random_rigs(tmp_path_factory):
    covered: Counter[str] = Counter()
    failures = []
    for seed in SLOW_SEEDS:
        truth = rig_truth(seed)
        archive = build(tmp_path_factory.mktemp(f"variant-{seed}"), seed, truth)
        ident = identify_archive(archive, load_parameters()).identification
        online = {name: e.as_dict() for name, e in ident.online.items()}
        errors = _errors(online, truth)
        covers = _covers(online, truth)
        covered.update(name for name, ok in covers.items() if ok)
        failures += [(seed, name, errors[name]) for name, ok in _within(errors).items() if not ok]
        print(seed, {name: f"{errors[name]:+.4g} {'in' if covers[name] else 'OUT'}" for name in COVERED})
    print(dict(covered))
    assert not failures, failures
    assert all(covered[name] >= 8 for name in COVERED), dict(covered)
