"""Plans: expansion counts, ordering by manual change, predictions, refusal over a rig limit."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from campaign.planning.limits import find_violations
from campaign.planning.plan import (
    Conditions,
    ManualStep,
    PlanError,
    Run,
    build_plan,
    check_plan,
    expand,
)
from campaign.planning.predict import (
    FIRST_CYCLES,
    PREDICTION_SAMPLE_RATE_HZ,
    Prediction,
    Predictor,
    experiment,
    peaks,
)
from campaign.planning.spec import load_campaign
from daq.hal import RigLimits
from model import load_parameters, simulate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "campaigns" / "paper-2016.toml"
QUICK = ROOT / "campaigns" / "quick.toml"

HEADER = 'name = "t"\nsettle_cycles = 1\nrecord_cycles = 2\n'


def sweep(accumulators: str, loads: str = "[20]", amplitude_m: float = 0.025, extra: str = "") -> str:
    return f"""
[[blocks]]
kind = "sweep"
excitations = [{{ frequency_hz = 1.0, amplitude_m = {amplitude_m} }}]
load_ohm = {loads}
accumulator_l = {accumulators}
{extra}
"""


def campaign_file(tmp_path: Path, text: str):
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def test_paper_matrix_expands_to_every_distinct_run():
    plan = expand(load_campaign(PAPER))
    kinds = [run.kind for run in plan.runs]
    # Section 4.1: 3 excitations × 4 loads online, 4 open circuit, 6 speeds × 4 loads offline;
    # Section 5: 2 + 4 + 4 validation runs, of which 4 repeat an identification condition.
    assert (kinds.count("sweep"), kinds.count("open_circuit"), kinds.count("offline_generator")) == (18, 4, 24)
    assert len({run.run_id for run in plan.runs}) == 46
    shared = plan.run("sweep-1hz-25mm-20ohm-0.32l-r1")
    assert shared.blocks == ("validate-load", "validate-accumulator")
    assert plan.run("sweep-0.5hz-25mm-11ohm-0.16l-r1").duration_s == 60.5  # 0.5 s at rest, 10 + 20 cycles at 0.5 Hz
    assert plan.run("offline-900rpm-40ohm-r1").conditions.as_dict() == {"load_ohm": 40.0, "drive_speed_rpm": 900.0}


def test_paper_plan_changes_each_accumulator_once_then_goes_offline():
    plan = expand(load_campaign(PAPER))
    assert [step.step_id for step in plan.manual_steps] == ["fit-0.16l", "fit-0.32l", "fit-0.5l", "fit-0.75l", "offline-setup"]
    assert isinstance(plan.entries[0], ManualStep)
    fitted = None
    for entry in plan.entries:
        if isinstance(entry, ManualStep):
            fitted = entry.accumulator_l if entry.action == "fit_accumulator" else "offline"
        else:
            assert fitted == ("offline" if entry.is_offline else entry.conditions.accumulator_l), entry.run_id
    assert plan.duration_s == plan.run_time_s + 5 * 900


def test_groups_by_accumulator_keeping_file_order_within(tmp_path):
    text = HEADER + sweep("[0.75, 0.16]", "[40, 11]") + sweep("[0.16]", "[30]")
    plan = expand(load_campaign(campaign_file(tmp_path, text)))
    assert [e.run_id if isinstance(e, Run) else e.step_id for e in plan.entries] == [
        "fit-0.16l",
        "sweep-1hz-25mm-40ohm-0.16l-r1",
        "sweep-1hz-25mm-11ohm-0.16l-r1",
        "sweep-1hz-25mm-30ohm-0.16l-r1",
        "fit-0.75l",
        "sweep-1hz-25mm-40ohm-0.75l-r1",
        "sweep-1hz-25mm-11ohm-0.75l-r1",
    ]


def test_repetitions_are_adjacent_and_a_shared_condition_records_the_longest(tmp_path):
    text = HEADER + sweep("[0.32]", extra="repetitions = 3") + sweep("[0.32]", extra="record_cycles = 5")
    runs = expand(load_campaign(campaign_file(tmp_path, text))).runs
    assert [run.run_id for run in runs] == [f"sweep-1hz-25mm-20ohm-0.32l-r{n}" for n in (1, 2, 3)]
    assert runs[0].record_s == 5.0 and runs[0].blocks == ("sweep-1", "sweep-2")
    assert runs[1].record_s == 2.0 and runs[1].blocks == ("sweep-1",)


def test_quick_campaign_covers_every_kind_and_is_short():
    plan = expand(load_campaign(QUICK))
    assert {run.kind for run in plan.runs} == {"sweep", "open_circuit", "offline_generator"}
    assert {step.action for step in plan.manual_steps} == {"fit_accumulator", "offline_setup"}
    assert all(run.duration_s <= 11.5 for run in plan.runs)  # 0.5 s at rest, 8 s settling, 3 s recorded
    assert plan.run_time_s <= 70.0  # three loads, so the demo's diagnosis holds out the middle one


def test_remaining_drops_complete_runs_and_their_manual_step():
    plan = expand(load_campaign(QUICK))
    done = {run.run_id for run in plan.groups[0].runs} | {plan.groups[1].runs[0].run_id}
    remaining = plan.remaining(done)
    assert remaining[0] == plan.groups[1].step
    assert [e.run_id for e in remaining if isinstance(e, Run)] == [r.run_id for r in plan.runs if r.run_id not in done]
    assert plan.remaining({run.run_id for run in plan.runs}) == ()


def test_predictions_simulate_each_distinct_condition_once(tmp_path, params):
    text = QUICK.read_text().replace('manual_step_s = 60', 'manual_step_s = 60\nrepetitions = 3')
    campaign = load_campaign(campaign_file(tmp_path, text))
    predictor = Predictor(params)
    plan = build_plan(campaign, predictor)
    assert len(plan.runs) == 27  # 9 conditions x 3 repetitions
    assert predictor.predictions_made == 9
    sweep_run = plan.predictions["sweep-1hz-25mm-20ohm-0.32l-r2"]
    assert 20e5 < sweep_run.peak_pressure_pa < 200e5  # above the 20 bar pre-charge (Table 1)
    assert sweep_run.peak_current_a > 0 and sweep_run.peak_force_n > 1e3
    offline = plan.predictions["offline-600rpm-20ohm-r1"]
    assert offline.peak_speed_rad_s == pytest.approx(600 * 2 * 3.141592653589793 / 60, rel=1e-3)
    assert offline.peak_pressure_pa is None and offline.peak_force_n is None
    assert plan.violations == ()
    assert check_plan(plan) is plan


def test_a_large_accumulator_is_predicted_after_it_has_charged(params):
    """Four cycles from rest under-predict a 0.75 L accumulator's peaks; the predictor goes on."""
    run = expand(load_campaign(PAPER)).run("sweep-1hz-25mm-20ohm-0.75l-r1")
    early = peaks(simulate(params, experiment(run.kind, run.conditions, FIRST_CYCLES), PREDICTION_SAMPLE_RATE_HZ).channels)
    settled = Predictor(params)(run)
    assert settled.peak_speed_rad_s > 1.05 * early.peak_speed_rad_s


def test_runs_over_a_limit_are_refused_each_with_value_and_limit(tmp_path, params):
    text = HEADER + sweep("[0.32]", "[20, 40]") + sweep("[0.32]", "[20]", amplitude_m=0.06)
    plan = build_plan(load_campaign(campaign_file(tmp_path, text)), Predictor(params))
    offending = {v.run_id for v in plan.violations}
    assert offending == {"sweep-1hz-60mm-20ohm-0.32l-r1"}
    with pytest.raises(PlanError) as caught:
        check_plan(plan)
    message = str(caught.value)
    speed = next(v for v in plan.violations if v.limit_field == "limits.generator_speed_max_rad_s")
    assert speed.predicted == plan.predictions["sweep-1hz-60mm-20ohm-0.32l-r1"].peak_speed_rad_s > 215.0
    assert f"{speed.predicted:.4g} rad/s exceeds the limit 215 rad/s (limits.generator_speed_max_rad_s)" in message


def test_excitation_limits_need_no_model():
    run = Run("sweep-3hz-120mm-20ohm-0.32l-r1", "sweep", Conditions(3.0, 0.12, 20.0, 0.32), 1, 1.0, 1.0, ("b",))
    calm = Prediction(peak_pressure_pa=50e5, peak_speed_rad_s=100.0, peak_current_a=3.0, peak_force_n=9e3)
    fields = {v.limit_field: v for v in find_violations(run, calm, RigLimits())}
    assert set(fields) == {"limits.displacement_max_m", "limits.velocity_max_m_s"}
    assert str(fields["limits.displacement_max_m"]).endswith("excitation amplitude 120 mm exceeds the limit 100 mm (limits.displacement_max_m)")


def test_cli_plan_writes_runs_as_json(tmp_path, regen):
    out = tmp_path / "plan.json"
    result = regen("plan", str(QUICK), "--json", str(out))
    assert result.returncode == 0, result.stderr
    assert "fit the 0.32 L accumulator" in result.stdout and "finishing about" in result.stdout
    document = json.loads(out.read_text())
    runs = {run["run_id"]: run for run in document["runs"]}
    sweep_run = runs["sweep-1hz-25mm-20ohm-0.32l-r1"]
    assert (sweep_run["kind"], sweep_run["frequency_hz"], sweep_run["amplitude_m"], sweep_run["load_ohm"], sweep_run["accumulator_l"]) == ("sweep", 1.0, 0.025, 20.0, 0.32)
    assert "load_ohm" not in runs["open-1hz-25mm-0.32l-r1"]
    assert runs["offline-300rpm-20ohm-r1"]["drive_speed_rpm"] == 300.0
    assert document["totals"]["manual_steps"] == 3


def test_cli_refuses_a_plan_over_a_limit_and_writes_nothing(tmp_path, regen):
    path = campaign_file(tmp_path, QUICK.read_text() + "\n[limits]\npressure_max_pa = 40e5\n")
    out = tmp_path / "plan.json"
    result = regen("plan", str(path), "--json", str(out))
    assert result.returncode == 3, result.stderr
    assert "sweep-1hz-25mm-20ohm-0.32l-r1: predicted peak pressure" in result.stderr
    assert "exceeds the limit 40 bar (limits.pressure_max_pa)" in result.stderr
    assert "sweep-1hz-25mm-40ohm-0.32l-r1" not in result.stderr  # 38 bar: within the limit
    assert not out.exists()


def test_cli_plan_with_a_bad_parameter_file_exits_2(tmp_path, regen):
    params = tmp_path / "params.toml"
    params.write_text("[k_v]\nvalue = 0.93\nunit = \"V*s/rad\"\n[j_t]\nvalue = 0.03\nunit = \"kg*m^2\"\n")
    result = regen("plan", str(QUICK), "--params", str(params))
    assert result.returncode == 2, result.stderr
    assert "unknown parameter 'j_t'" in result.stderr
