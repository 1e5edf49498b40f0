"""The next campaign's design (issue 22; model/design/, `regen diagnose --propose`): a pair
confounded on the archive's runs is separated by a run the archive lacks; a pair no
feasible run separates gives "no separating design" and the transducer that would; the
proposal written as a campaign file is one the planner takes, within its budget.

The rivals are made as the diagnosis makes them: a cause drawn at random (seeded) in one
rival, its confounded partner calibrated to that rival's prediction of the archive's runs
(tests/propose_case.py). The design sees the rivals, never which one is the rig."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from campaign.planning.plan import expand
from campaign.planning.proposal_file import proposed_campaign, why, write_campaign
from campaign.planning.spec import load_campaign
from model import load_parameters
from model.design.candidates import CandidateRun
from model.design.criterion import T_SEPARATED, discrimination
from model.design.features import TANK, Rival, predict_features
from model.design.greedy import Budget
from model.design.precision import select_for_precision
from model.design.propose import INTERNAL_SENSORS, propose
from model.vocabulary import COMPARED_CHANNELS
from tests.cli import ROOT
from tests.propose_case import calibrated, noise_model

CHANNELS = list(COMPARED_CHANNELS)
ARCHIVE_RUN = CandidateRun("sweep", 0.32, 1.0, 0.025, 20.0, settle_s=2.0, record_s=2.0, rest_s=0.5)
"""The narrow archive: one load, one speed, where the pair is confounded."""
GRID = [CandidateRun("sweep" if load else "open_circuit", 0.32, f, a, load, settle_s=2.0, record_s=2.0, rest_s=0.5)
        for f in (0.5, 1.0) for a in (0.015, 0.025) for load in (None, 20.0, 80.0)]
BUDGET = Budget(budget_s=300.0, manual_step_s=60.0)


@pytest.fixture(scope="module")
def coulomb_or_back_pressure():
    """A Coulomb torque drawn at random; a back pressure (with k_T, C_v, eta_v) calibrated to
    the Coulomb rival's prediction of the archive run: confounded there."""
    rng = np.random.default_rng(22)
    nominal = load_parameters()
    coulomb = Rival("shaft_misalignment", nominal.with_values({"coulomb_torque_nm": rng.uniform(0.05, 0.1)}),
                    {"coulomb_torque_nm": 0.003, "k_t": 0.002})
    noise = noise_model(CHANNELS)
    target = predict_features(coulomb, ARCHIVE_RUN, CHANNELS)
    start = nominal.with_values({"back_pressure_pa": 0.5e5})
    back = calibrated(start, ["back_pressure_pa", "k_t", "c_v_nm_s_rad", "eta_v_nominal"], [ARCHIVE_RUN], [target],
                      CHANNELS, noise)
    return [coulomb, Rival("motor_back_pressure", back, {"back_pressure_pa": 2e3, "k_t": 0.002})], noise


@pytest.fixture(scope="module")
def coulomb_proposal(coulomb_or_back_pressure):
    rivals, noise = coulomb_or_back_pressure
    return propose(rivals, GRID, CHANNELS, noise, BUDGET, INTERNAL_SENSORS)


def test_a_pair_confounded_at_the_archive_run_is_separated_by_a_run_the_archive_lacks(coulomb_or_back_pressure,
                                                                                      coulomb_proposal):
    rivals, noise = coulomb_or_back_pressure
    at_archive = discrimination(*(predict_features(r, ARCHIVE_RUN, CHANNELS) for r in rivals), noise)
    assert at_archive < T_SEPARATED, f"the case needs a pair confounded on the archive (T = {at_archive:.1f})"
    proposal = coulomb_proposal
    (verdict,) = proposal.pairs
    assert verdict.separated and verdict.design ** 2 >= T_SEPARATED
    assert proposal.runs and all(r.run != ARCHIVE_RUN for r in proposal.runs)
    assert proposal.cost_s <= BUDGET.budget_s
    first = proposal.runs[0]
    assert set(first.outcomes) == {"shaft_misalignment", "motor_back_pressure"}
    assert first.separation[verdict.pair] ** 2 > at_archive


def test_rivals_no_feasible_run_separates_give_no_separating_design_and_the_tank_transducer():
    """A tank pressure raised by d with the refill preload raised by d, against a back
    pressure d on the nominal tank: the same motor outlet pressure and refilling level on
    every run of a grid that spans only the archive's speed and loads."""
    d = float(np.random.default_rng(7).uniform(0.4e5, 0.8e5))
    nominal = load_parameters()
    back = Rival("motor_back_pressure", nominal.with_values({"back_pressure_pa": d, "p_cv_refill_pa": 0.1e5}),
                 {"back_pressure_pa": 2e3})
    tank = Rival("return_pressure", nominal.with_values({"return_gauge_pa": 1e5 + d,
                                                         "p_cv_refill_pa": 0.1e5 + d}), {"return_gauge_pa": 2e3})
    grid = [CandidateRun("sweep", 0.32, 1.0, 0.025, load, settle_s=2.0, record_s=2.0) for load in (11.0, 20.0, 40.0)]
    proposal = propose([back, tank], grid, CHANNELS, noise_model(CHANNELS), BUDGET, INTERNAL_SENSORS)
    (verdict,) = proposal.pairs
    assert proposal.no_separating_design == (verdict,) and not verdict.separated and not proposal.runs
    assert verdict.sensor is not None and verdict.sensor.sensor.channel == TANK and verdict.sensor.separates
    assert abs(verdict.sensor.outcomes["return_pressure"] - verdict.sensor.outcomes["motor_back_pressure"]) == \
        pytest.approx(d, rel=1e-6)


def test_the_proposal_is_a_campaign_file_the_planner_takes_within_its_budget(coulomb_proposal, tmp_path, regen):
    proposal = coulomb_proposal
    base = tomllib.loads((ROOT / "campaigns" / "quick.toml").read_text())
    path = tmp_path / "next.toml"
    write_campaign(path, proposed_campaign(base, proposal, "next", "separate the rivals"), "proposed\nby a test")
    campaign = load_campaign(path)
    assert [b.why for b in campaign.blocks] and all("shaft_misalignment vs motor_back_pressure" in b.why
                                                    for b in campaign.blocks)
    assert expand(campaign).duration_s == pytest.approx(proposal.cost_s) and proposal.cost_s <= BUDGET.budget_s
    proc = regen("plan", str(path), "--json", str(tmp_path / "plan.json"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    totals = json.loads((tmp_path / "plan.json").read_text())["totals"]
    assert totals["duration_s"] <= BUDGET.budget_s and totals["runs"] == len(proposal.runs)


def diagnosis_json(rivals, noise, archive) -> dict:
    """What regen diagnose --json writes of the rivals (model/diagnosis/rivals.py), for these rivals."""
    nominal = load_parameters()
    members = [{"cause": r.cause, "values": {k: v for k, v in r.params.values().items() if v != nominal[k]},
                "std": dict(r.std)} for r in rivals]
    return {"archive": str(archive),
            "rivals": {"members": members, "nominal_parameters": nominal.values(), "noise_std_si": dict(noise.noise_std),
                       "model_form_std_si": dict(noise.form_std), "measured_channels": CHANNELS, "told_apart": {}}}


@pytest.mark.slow
def test_a_diagnosis_json_without_rivals_is_refused_with_the_fix(tmp_path, regen):
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"archive": str(tmp_path), "summary": "written before issue 22"}))
    proc = regen("diagnose", str(path), "--propose", str(tmp_path / "next.toml"))
    assert proc.returncode == 2 and "no 'rivals'" in proc.stderr and "run regen diagnose again" in proc.stderr
    assert not (tmp_path / "next.toml").exists()


@pytest.mark.slow
def test_regen_diagnose_proposes_from_a_saved_json_a_campaign_regen_plan_takes(coulomb_or_back_pressure, tmp_path,
                                                                               regen):
    from tests.diagnose_rig import CAMPAIGN

    rivals, noise = coulomb_or_back_pressure
    archive = tmp_path / "archive"
    archive.mkdir()
    (archive / "campaign.toml").write_text(CAMPAIGN.format(settle_s=2.0, record_s=2.0, tag="propose", rate=2000,
                                                           loads=[20], accumulators=[0.32]))
    saved = tmp_path / "diagnosis.json"
    saved.write_text(json.dumps(diagnosis_json(rivals, noise, archive)))
    proc = regen("diagnose", str(saved), "--propose", str(tmp_path / "next.toml"), "--budget-min", "5")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "shaft_misalignment vs motor_back_pressure: separated" in proc.stdout
    plan = regen("plan", str(tmp_path / "next.toml"), "--json", str(tmp_path / "plan.json"))
    assert plan.returncode == 0, plan.stdout + plan.stderr
    assert json.loads((tmp_path / "plan.json").read_text())["totals"]["duration_s"] <= 5 * 60


def test_a_wide_interval_is_shrunk_and_the_notes_say_by_how_much(coulomb_or_back_pressure):
    """The Coulomb rival's torque given a wide interval (+-30 %): the design removes most of
    its variance, and each run's note says its share."""
    rivals, noise = coulomb_or_back_pressure
    coulomb, back = rivals
    wide = Rival(coulomb.cause, coulomb.params, {**coulomb.std, "coulomb_torque_nm": 0.15 * coulomb.params["coulomb_torque_nm"]})
    proposal = propose([wide, back], GRID, CHANNELS, noise, BUDGET)
    assert proposal.pairs[0].separated and proposal.cost_s <= BUDGET.budget_s
    shares = [r.narrows["shaft_misalignment.coulomb_torque_nm"] for r in proposal.runs]
    assert max(shares) > 0.5 and all(0.0 <= s <= 1.0 for s in shares)
    assert "of the variance of shaft_misalignment.coulomb_torque_nm" in why(proposal.runs[0])


def test_precision_runs_go_where_the_poorly_determined_value_is_seen():
    """Two candidates, one informative on the poorly determined value only: it is added."""
    runs = [CandidateRun("sweep", 0.32, 1.0, 0.025, load) for load in (20.0, 40.0)]
    std, poorly = np.array([1.0, 1.0]), np.array([True, False])
    infos = [[np.diag([0.0, 100.0])], [np.diag([100.0, 0.0])]]
    assert select_for_precision(runs, infos, [(std, poorly)], [], BUDGET) == [1]
    assert select_for_precision(runs, infos, [(std, np.array([False, False]))], [], BUDGET) == []
