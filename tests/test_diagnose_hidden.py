"""Hidden effects the diagnosis must find (issue 6).

Each test draws an effect's magnitude at random (seeded) in a physically plausible range,
hides it in the simulated rig (parameter overrides the host never sees), records a small
campaign (3 loads x 2 accumulators, 3 s at 10 kHz each) through the real path: the
simulated rig's CAN nodes, the virtual CAN FD bus, the recorder's HDF5 run files
(tests/diagnose_rig.py). The diagnosis reads only those files. It must name the effect
first (or, where it is declared confounded, among the first finding's alternatives),
claim no other cause, recover the magnitude, and cut the most affected channel's held-out
NRMSE by at least half. A sensor skew is a measurement effect the simulated rig does not
have: its test records straight from the model with one channel delayed.

The CAN path is not deterministic to the sample (the rig's state when each record
starts depends on thread timing), so magnitudes are checked to 20-25 %, not to their
intervals. By default one test per mechanism family runs: rotor (shaft_misalignment), generator
circuit (rectifier_drop, through the CLI in tests/test_diagnose_cli.py), motor node
(motor_leakage), measurement (sensor_skew), plus no effect and the unlisted windage; the
others (motor_back_pressure, entrained_air, accumulator_precharge, two causes at once)
are marked slow (pytest -m slow), each about half a minute.
"""

from __future__ import annotations

import numpy as np
import pytest

from campaign.analysis.diagnosis import read_archive
from model import load_parameters
from model.diagnosis import diagnose
from model.executor import executor_for
from tests.diagnose_rig import record_direct, record_through_can

SEED = 6


def hidden_effect(mechanism: str, rng: np.random.Generator) -> dict[str, float]:
    """A plausible magnitude of each mechanism, drawn at random."""
    draw = {
        "motor_back_pressure": lambda: {"back_pressure_pa": rng.uniform(1.0e5, 3.0e5),
                                        "back_pressure_pa_s_m3": rng.uniform(0.5e9, 1.5e9)},
        "shaft_misalignment": lambda: {"coulomb_torque_nm": rng.uniform(0.1, 0.4)},
        "rectifier_drop": lambda: {"rectifier_drop_v": rng.uniform(1.0, 2.0)},
        "entrained_air": lambda: {"air_ratio": rng.uniform(0.003, 0.02)},
        "accumulator_precharge": lambda: {"p_precharge_gauge_pa": rng.choice([rng.uniform(12e5, 16e5),
                                                                               rng.uniform(24e5, 28e5)])},
        "motor_leakage": lambda: {"leak_speed_m3_s_pa_rad": rng.uniform(1.5e-14, 5e-14)},
    }
    return draw[mechanism]()


@pytest.fixture(scope="module")
def executor():
    with executor_for(None, 2) as ex:
        yield ex


def diagnosed(archive, executor) -> dict:
    runs, aside = read_archive(archive)
    assert not aside and len(runs) == 6
    return diagnose(runs, load_parameters(), executor).to_json()


def assert_named(js: dict, mechanism: str, hidden: dict[str, float]) -> None:
    """Named first (or a declared alternative of the first), nothing else claimed, the
    magnitude recovered, the most affected channel's held-out NRMSE at least halved."""
    assert js["significant"], js["summary"]
    first = js["findings"][0]
    assert mechanism == first["cause"] or mechanism in first["alternatives"], first
    assert {f["cause"] for f in js["findings"]} <= {mechanism, *first["alternatives"]}, js["findings"]
    worst = max(js["baseline"], key=js["baseline"].get)
    gain = first["gain"][worst]
    assert gain["nrmse_after"] <= 0.5 * gain["nrmse_before"], (worst, gain)
    if first["cause"] == mechanism:
        for name, value in hidden.items():
            assert first["parameters"][name] == pytest.approx(value, rel=0.25), name


@pytest.mark.parametrize("mechanism", [
    "shaft_misalignment",
    "motor_leakage",
    pytest.param("motor_back_pressure", marks=pytest.mark.slow),
    pytest.param("entrained_air", marks=pytest.mark.slow),
    pytest.param("accumulator_precharge", marks=pytest.mark.slow),
    pytest.param("rectifier_drop", marks=pytest.mark.slow),
])
def test_hidden_mechanism_is_named_and_its_gain_measured(tmp_path, executor, mechanism):
    hidden = hidden_effect(mechanism, np.random.default_rng([SEED, len(mechanism)]))
    js = diagnosed(record_through_can(tmp_path / mechanism, hidden, seed=SEED), executor)
    assert_named(js, mechanism, hidden)


@pytest.mark.slow  # keeps the default suite under 5 minutes on 2 cores; run with make test-slow
def test_hidden_sensor_skew_is_found_on_its_channel(tmp_path, executor):
    rng = np.random.default_rng([SEED, 11])
    channel = str(rng.choice(["speed_rad_s", "p_motor_pa", "voltage_v"]))
    delay_s = float(rng.uniform(0.008, 0.02))
    js = diagnosed(record_direct(tmp_path / "skew", skew_s={channel: delay_s}, seed=SEED), executor)
    assert js["significant"], js["summary"]
    first = js["findings"][0]
    assert first["cause"] == "sensor_skew" and first["balance"] == "measurement"
    assert first["parameters"][f"skew_{channel}_s"] == pytest.approx(delay_s, abs=1e-3)
    others = [v for k, v in first["parameters"].items() if k != f"skew_{channel}_s"]
    assert max(abs(v) for v in others) < 1e-3
    gain = first["gain"][channel]
    assert gain["nrmse_after"] <= 0.5 * gain["nrmse_before"]
    assert js["skews_s"][channel] == pytest.approx(delay_s, abs=1e-3)


def test_no_hidden_effect_is_not_significant_on_a_dask_cluster(tmp_path):
    from distributed import LocalCluster

    archive = record_through_can(tmp_path / "none", {}, seed=SEED)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with executor_for(cluster.scheduler_address) as dask:
            js = diagnosed(archive, dask)
    assert js["significant"] is False and js["findings"] == []
    assert "no cause is claimed" in js["summary"]
    assert not [u for u in js["unexplained"] if u["kind"] == "balance_term"]


def test_an_effect_the_library_does_not_have_is_unknown_on_the_rotor_balance(tmp_path, executor):
    c_w = float(np.random.default_rng([SEED, 13]).uniform(1.5e-5, 4e-5))
    js = diagnosed(record_through_can(tmp_path / "windage", {"quadratic_drag_nm_s2_rad2": c_w}, seed=SEED), executor)
    assert js["significant"], js["summary"]
    assert [f["cause"] for f in js["findings"]] == ["unknown"]
    unknown = js["findings"][0]
    assert unknown["balance"] == "rotor" and unknown["term"] == "omega*|omega|"
    assert unknown["parameters"]["coefficient"] == pytest.approx(c_w, rel=0.1)
    for cand in js["ranking"][0]["candidates"]:  # a named cause that helps is refused for its balance
        assert not cand["significant"] or "omega*|omega|" in cand["contradiction"], cand


@pytest.mark.slow
def test_two_hidden_effects_are_both_found(tmp_path, executor):
    rng = np.random.default_rng([SEED, 2])
    hidden = {**hidden_effect("shaft_misalignment", rng), **hidden_effect("rectifier_drop", rng)}
    js = diagnosed(record_through_can(tmp_path / "two", hidden, seed=SEED), executor)
    assert js["significant"]
    named = [{f["cause"], *f["alternatives"]} for f in js["findings"]]
    assert len(js["findings"]) == 2
    assert any("shaft_misalignment" in n for n in named) and any("rectifier_drop" in n for n in named)
    rectifier = next(f for f in js["findings"] if f["cause"] == "rectifier_drop")
    assert rectifier["parameters"]["rectifier_drop_v"] == pytest.approx(hidden["rectifier_drop_v"], rel=0.2)
    assert rectifier["gain"]["voltage_v"]["nrmse_after"] <= 0.5 * rectifier["gain"]["voltage_v"]["nrmse_before"]
