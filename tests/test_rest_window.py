"""The rest window: `regen run` records each hydraulic run at rest before its motion, and
identification reads the tank pressure there, where the line is vented.

The rig is drawn at random (daq/sim/variants.py, `variant = "random"` with a seeded seed)
with an open tank and with a boosted one (its pressure drawn too, in [simulated_rig.truth]);
the truth is sealed from the archive and the code under test reads only the archive. With
an open tank the line falls to vacuum while the shaft coasts, the transducers read their
rail (NaN) and the record windows are too broken for identification: the rest windows
still read the tank. A constant back
pressure at the motor's outlet (the motor_back_pressure mechanism) holds the line above
the tank even at rest: the same rig with one clearly present is the case where the line
is not vented, which the fit must recognise and bracket."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from campaign.analysis.identification import read_records, read_rest_readings
from campaign.execution.execute import run_campaign
from campaign.planning.fields import CampaignError
from campaign.planning.spec import REST_S, parse_campaign
from daq.archive import Archive
from daq.sim.variants import draw_variant
from model import load_parameters
from model.identification.return_pressure import fit_return_pressure_refill

RETURN_PA = 0.2e5
RATE_HZ = 1000

CAMPAIGN = """
name = "rest"
description = "two short hydraulic runs over an accumulator change"
sample_rate_hz = {rate}
manual_step_s = 60

[simulated_rig]
noise_counts = 2.0
seed = {seed}
variant = "random"

[simulated_rig.truth]
return_gauge_pa = {tank_pa!r}
back_pressure_pa = {back_pressure_pa!r}

[bus]
interface = "virtual"
channel = "regen-rest"

[[blocks]]
name = "open"
kind = "open_circuit"
excitations = [{{ frequency_hz = 1.0, amplitude_m = 0.020 }}]
accumulator_l = [0.16]
settle_s = 1.0
record_s = 1.5
"""
SLOW_SWEEP = """
[[blocks]]
name = "slow"
kind = "sweep"
excitations = [{ frequency_hz = 0.5, amplitude_m = 0.025 }]
load_ohm = [40]
accumulator_l = [0.32]
settle_s = 1.0
record_s = 2.0
"""


def _record(folder: Path, tank: str, back_pressure_pa: float, extra_blocks: str = "") -> tuple[Path, dict[str, float]]:
    """An archive recorded by a random rig with an open or a boosted tank and this
    constant back pressure at the motor outlet; the sealed truth."""
    rng = np.random.default_rng([20160386, len(tank)])
    seed = int(rng.integers(1, 100_000))
    tank_pa = {"open": 0.0, "boosted": float(rng.uniform(1.5e5, 3.0e5))}[tank]
    campaign = folder / "rest.toml"
    campaign.write_text(CAMPAIGN.format(rate=RATE_HZ, seed=seed, tank_pa=tank_pa, back_pressure_pa=back_pressure_pa)
                        + extra_blocks)
    truth = {**draw_variant(seed), "return_gauge_pa": tank_pa, "back_pressure_pa": back_pressure_pa}
    return run_campaign(campaign, folder / "archive").root, truth


@pytest.fixture(scope="module", params=["open", "boosted"])
def recorded(tmp_path_factory, request):
    """Vented at rest: no constant back pressure at the motor outlet."""
    return _record(tmp_path_factory.mktemp(request.param), request.param, 0.0, SLOW_SWEEP)


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    """The line held above the tank at rest by a clearly present outlet back pressure."""
    rng = np.random.default_rng(1066)
    return _record(tmp_path_factory.mktemp("held"), "boosted", float(rng.uniform(0.5e5, 2.0e5)))


def test_every_hydraulic_run_file_starts_with_its_rest_window(recorded):
    archive, _ = recorded
    runs = list(Archive(archive).runs())
    assert {run.kind for run in runs} == {"sine", "open_circuit"}
    for run in runs:
        rest = run.rest()
        assert run.state == "complete" and run.conditions["rest_s"] == REST_S
        assert rest is not None and rest.n_samples == round(REST_S * RATE_HZ)
        assert rest.time_s()[-1] < run.t0_s and rest.t0_s == pytest.approx(-REST_S)
        assert np.max(np.abs(rest.channels["speed_rad_s"])) < 1.0
        assert np.ptp(rest.channels["displacement_m"]) < 1e-3
        assert any("rest window" in message for message in run.events()["message"])
        assert np.ptp(run.channel("displacement_m")) > 0.03  # the record window is the motion, as before


def test_the_tank_pressure_is_read_from_the_rest_windows(recorded):
    archive, truth = recorded
    assert "truth" not in tomllib.loads((archive / "campaign.toml").read_text())["simulated_rig"]  # sealed
    records, _ = read_records(archive)
    readings = read_rest_readings(archive)
    assert sorted(readings) == sorted(run.run_id for run in Archive(archive).runs())
    params = load_parameters()
    fit = fit_return_pressure_refill(records, a_cap_m2=params["a_cap_m2"], a_rod_m2=params["a_rod_m2"], rest=readings)
    estimate = fit.estimates["return_gauge_pa"]
    print(f"tank pressure: truth {truth['return_gauge_pa'] / 1e5:.4f} bar, estimate {estimate.value / 1e5:.4f} bar, "
          f"95 % CI [{estimate.ci95[0] / 1e5:.4f}, {estimate.ci95[1] / 1e5:.4f}]")
    assert fit.figure["determined"] and fit.figure["pressurised_at_rest"] == []
    assert abs(estimate.value - truth["return_gauge_pa"]) <= RETURN_PA
    assert set(fit.runs_used) >= set(readings)


def test_a_line_held_above_the_chambers_at_rest_is_said_and_bracketed(held):
    """The rest window shows the line above the chambers: the closed outlet valves'
    leakage may lift the chambers off the tank pressure, so the window does not read it."""
    archive, truth = held
    records, _ = read_records(archive)
    readings = read_rest_readings(archive)
    (run_id, rest), = readings.items()
    assert rest["p_acc_pa"] - rest["p_cap_pa"] > 0.2e5  # the physics the check is about
    params = load_parameters()
    fit = fit_return_pressure_refill(records, a_cap_m2=params["a_cap_m2"], a_rod_m2=params["a_rod_m2"], rest=readings)
    estimate = fit.estimates["return_gauge_pa"]
    print(f"held line: truth {truth['return_gauge_pa'] / 1e5:.4f} bar, bracket [{estimate.ci95[0] / 1e5:.4f}, "
          f"{estimate.ci95[1] / 1e5:.4f}] bar; {fit.figure['detail']}")
    assert not fit.figure["determined"] and fit.figure["pressurised_at_rest"] == [run_id]
    assert "pressurised" in fit.figure["detail"] and "rest_s" in fit.figure["detail"]
    assert estimate.ci95[1] - estimate.ci95[0] >= fit.evidence["p_cv_pa"].value  # the bracket, not a reading


def _campaign(**top) -> dict:
    sweep = {"kind": "sweep", "excitations": [{"frequency_hz": 1.0, "amplitude_m": 0.025}], "load_ohm": [20],
             "accumulator_l": [0.32]}
    return {"name": "x", "settle_s": 1.0, "record_s": 1.0, **top, "blocks": [sweep]}


def test_rest_s_is_checked_and_offline_runs_have_none():
    assert parse_campaign(_campaign()).blocks[0].timing.rest_s == REST_S
    assert parse_campaign(_campaign(rest_s=0)).blocks[0].timing.rest_s == 0.0
    with pytest.raises(CampaignError, match="rest_s"):
        parse_campaign(_campaign(rest_s=-1.0))
    offline = {"kind": "offline_generator", "drive_speed_rpm": [300], "load_ohm": [20], "rest_s": 0.5}
    with pytest.raises(CampaignError, match=r"blocks\[1\].rest_s"):
        parse_campaign({**_campaign(), "blocks": [_campaign()["blocks"][0], offline]})
    offline.pop("rest_s")
    assert parse_campaign({**_campaign(), "blocks": [offline]}).blocks[0].timing.rest_s == 0.0
