"""Hidden effects the diagnosis must find on rigs that are not the model (issues 6, 11).

Every case runs on a random rig drawn from daq/sim/variants.py (tests/diagnose_rig.py's
``rig_truth``), with one effect hidden on top at a seeded random magnitude, recorded into
run files (3 loads x 2 accumulators, 2 s at 2 kHz). The diagnosis reads only those files
and starts from the paper's parameter set. A listed mechanism must be named first (or be
a declared alternative of the first finding), nothing else claimed, and the final model
must at least halve the held-out NRMSE of the channel it affects most; a variant with
nothing hidden claims no library cause and its calibrated model is near the noise; the
unlisted windage term is ``unknown`` on the rotor balance.

Default tests are kept short: a Coulomb torque recorded straight from the model and a null variant,
each with a reduced candidate list (the hidden mechanism, its confounded partner and a
decoy) and one cause at most. The open tank, the windage, the full library on every
mechanism, two causes at once, a sensor skew, the found/missed table over seeds and the
null false-positive rate are slow (pytest -m slow).
"""

from __future__ import annotations

import numpy as np
import pytest

from model.executor import executor_for
from model.mechanisms import BUILD_READINGS, MECHANISM_BY_ID
from tests.diagnose_cases import (
    LISTED,
    NONE,
    WINDAGE,
    case_truth,
    diagnosed_case,
    null_units_tests,
    outcome,
)
from tests.diagnose_rig import record_direct, rig_truth

SEED = 6
FEW = ("shaft_misalignment", "motor_back_pressure", "return_pressure")
"""The reduced candidate list of the default tests: the hidden mechanism, its confounded
partner, and a decoy acting on the same balance."""
ONE = 1
"""Causes the default tests let forward selection combine."""
NULL_NOISE_MULTIPLE = 1.5
"""A null variant's calibrated model is within this many times the noise (every open value
it draws is calibrated; measured 1.2-1.4x on seeds 1, 2, 3, 6, 11, 12, 13)."""


@pytest.fixture(scope="module")
def executor():
    with executor_for(None, 2) as ex:
        yield ex


def assert_named(js: dict, mechanism: str, hidden: dict[str, float]) -> None:
    """Named first (or a declared alternative of the first), nothing else claimed, the
    affected channel's held-out NRMSE at least halved, the leading magnitude recovered."""
    row = outcome(js, mechanism, SEED)
    assert js["significant"], js["summary"]
    first = js["findings"][0]
    assert {f["cause"] for f in js["findings"]} <= {first["cause"], *first["alternatives"]}, js["findings"]
    assert row["passed"], (row, js["summary"])
    if first["cause"] == mechanism:  # the leading parameter (a back pressure's flow slope is poorly determined)
        name, value = next(iter(hidden.items()))
        assert first["parameters"][name] == pytest.approx(value, rel=0.25, abs=0.05e5), name
    assert js["summary"].startswith("The calibrated nominal model is ")


@pytest.mark.slow
def test_shaft_misalignment_on_a_variant(tmp_path, executor):
    _, hidden = case_truth("shaft_misalignment", SEED)
    js = diagnosed_case(tmp_path, "shaft_misalignment", SEED, executor, mechanisms=FEW, max_causes=ONE)
    assert_named(js, "shaft_misalignment", hidden)


@pytest.mark.slow
def test_shaft_misalignment_on_a_variant_through_the_can_path(tmp_path, executor):
    _, hidden = case_truth("shaft_misalignment", SEED)
    js = diagnosed_case(tmp_path, "shaft_misalignment", SEED, executor, through_can=True, mechanisms=FEW,
                        max_causes=ONE)
    assert_named(js, "shaft_misalignment", hidden)


@pytest.mark.slow
def test_an_open_tank_is_named_return_pressure_on_a_variant(tmp_path, executor):
    _, hidden = case_truth("return_pressure", SEED)
    js = diagnosed_case(tmp_path, "return_pressure", SEED, executor, mechanisms=FEW, max_causes=ONE)
    assert_named(js, "return_pressure", hidden)
    assert "refilling chamber" in js["findings"][0]["evidence"]


def test_a_variant_with_nothing_hidden_claims_no_cause_and_says_how_far_it_is(tmp_path, executor):
    js = diagnosed_case(tmp_path, NONE, SEED, executor, mechanisms=FEW, max_causes=ONE)
    assert outcome(js, NONE, SEED)["passed"], js["findings"]
    error = js["model_error"]["nominal"]
    assert error["noise_multiple"] < NULL_NOISE_MULTIPLE, js["summary"]  # calibrated in full: down to the noise
    assert set(error["channels"]) >= {"p_acc_pa", "speed_rad_s", "voltage_v"}
    assert js["summary"].startswith(f"The calibrated nominal model is {error['noise_multiple']:.1f}x the measurement "
                                    "noise off")
    assert "Nothing beats the measurement noise" in js["summary"]
    assert js["calibration"]["reference"].keys() == js["calibration"]["nominal"].keys()
    readings = {r["name"]: r for r in js["readings"]}  # each build reading against its other value
    assert set(readings) == set(BUILD_READINGS)
    for name, r in readings.items():
        assert r["chosen"] == js["calibration"]["reference"][name] and {r["chosen"], r["other"]} == {0.0, 1.0}
        assert f"({name} = {r['chosen']:g})" in js["summary"]
    undetermined = [r for r in readings.values() if not r["determined"]]
    assert js["summary"].count("not determined by these runs") == len(undetermined), js["summary"]


@pytest.mark.slow
def test_an_effect_the_library_does_not_have_is_unknown_on_the_rotor_balance(tmp_path, executor):
    _, hidden = case_truth(WINDAGE, SEED)
    js = diagnosed_case(tmp_path, WINDAGE, SEED, executor, mechanisms=FEW, max_causes=ONE)
    assert outcome(js, WINDAGE, SEED)["passed"], (js["findings"], js["summary"])
    unknown = next(f for f in js["findings"] if f["cause"] == "unknown")
    assert unknown["term"] == "omega*|omega|"
    assert unknown["parameters"]["coefficient"] == pytest.approx(hidden["quadratic_drag_nm_s2_rad2"], rel=0.15)
    for cand in js["ranking"][0]["candidates"]:  # a named cause that helps is refused for its balance
        assert not cand["significant"] or "omega*|omega|" in cand["contradiction"], cand


@pytest.mark.slow
@pytest.mark.parametrize("mechanism", LISTED)
def test_every_listed_mechanism_on_a_variant_with_the_whole_library(tmp_path, executor, mechanism):
    _, hidden = case_truth(mechanism, SEED)
    assert_named(diagnosed_case(tmp_path, mechanism, SEED, executor), mechanism, hidden)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("case", [*LISTED, NONE, WINDAGE])
def test_found_missed_over_seeds(tmp_path, executor, case, seed):
    """The table of docs/diagnosis.md, one cell per test (python tests/diagnose_cases.py prints it)."""
    js = diagnosed_case(tmp_path, case, seed, executor)
    row = outcome(js, case, seed)
    assert row["passed"], (row, js["summary"])


NULL_SEEDS = (11, 12, 13, 14, 15, 16)


@pytest.mark.slow
def test_the_paired_test_rarely_passes_a_candidate_on_null_variants(tmp_path, executor):
    hits = total = 0
    for seed in NULL_SEEDS:
        js = diagnosed_case(tmp_path, NONE, seed, executor)
        assert outcome(js, NONE, seed)["passed"], js["findings"]
        assert js["model_error"]["nominal"]["noise_multiple"] < NULL_NOISE_MULTIPLE, (seed, js["summary"])
        h, t = null_units_tests(js)
        hits, total = hits + h, total + t
    assert hits <= 0.1 * total, (hits, total)


STRUCTURAL_SEEDS = tuple(range(1, 11))
STRUCTURAL_NOISE_MULTIPLE = 3.0
"""Issue 21: a null rig with the variants' structural differences ends within this many
times the noise, nothing claimed."""


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "issue 21, not met at 9ebb85b (docs/diagnosis.md, 'On rigs with the structural variants'): the "
    "pre-charge is claimed at seeds 4 and 8, whose rigs have 3 and 6 % of the shell not gas (above the "
    "switch-on a share phi and a pre-charge lower by (1 - phi)^k give the same compliance), and seed 6 "
    "ends at 3.8x the noise"))
def test_null_variants_with_structural_differences_claim_nothing_and_end_near_the_noise(tmp_path, executor):
    """Issue 21's structural rigs (daq/sim/variants.py STRUCTURAL_CHOICES drawn on top of a
    null variant): Boes' reading chosen, the gas short of the shell the library's
    accumulator_gas_share (naming it is the rig's, not a claim), the progressive valve
    opening and the turbulent leakage unmodelled. No other cause claimed, within 3x the
    noise held out, and every final bound hit in the JSON with its side."""
    for seed in STRUCTURAL_SEEDS:
        js = diagnosed_case(tmp_path / str(seed), NONE, seed, executor, max_causes=ONE, structure=True)
        row = outcome(js, NONE, seed, structure=True)
        assert row["passed"], (seed, js["findings"], js["summary"])
        assert js["model_error"]["final"]["noise_multiple"] < STRUCTURAL_NOISE_MULTIPLE, (seed, js["summary"])
        for hit in js["at_bound"]["final"]:
            assert hit["side"] in ("lower", "upper") and hit["data_want"] in ("below the bound", "above the bound",
                                                                              "inside"), hit


@pytest.mark.slow
def test_hidden_sensor_skew_is_found_on_its_channel(tmp_path, executor):
    rng = np.random.default_rng([SEED, 11])
    channel = str(rng.choice(["speed_rad_s", "p_motor_pa", "voltage_v"]))
    delay_s = float(rng.uniform(0.008, 0.02))
    root = record_direct(tmp_path / "skew", rig_truth(SEED, NONE)[0], skew_s={channel: delay_s}, seed=SEED)
    from campaign.analysis.diagnosis import read_archive
    from model import load_parameters
    from model.diagnosis import diagnose

    runs, _ = read_archive(root)
    js = diagnose(runs, load_parameters(), executor).to_json()
    first = js["findings"][0]
    assert first["cause"] == "sensor_skew" and first["balance"] == "measurement"
    assert first["parameters"][f"skew_{channel}_s"] == pytest.approx(delay_s, abs=1e-3)
    gain = first["gain"][channel]
    assert gain["nrmse_after"] <= 0.5 * gain["nrmse_before"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "known miss (docs/diagnosis.md, Limits): a Coulomb torque and a rectifier drop at once; the "
    "rectifier candidate beats the noise (z = 118) but its paired t over 8 held-out strokes has "
    "p = 0.016 against 0.05/8, so nothing is claimed (at 963d140 and 83201f0 alike); ranking on "
    "the training runs with a fixed-sequence test (branch h/select) finds both"))
def test_two_hidden_effects_are_both_found(tmp_path, executor):
    from campaign.analysis.diagnosis import read_archive
    from daq.sim.variants import draw_mechanisms
    from model import load_parameters
    from model.diagnosis import diagnose

    hidden = draw_mechanisms(SEED, ["shaft_misalignment", "rectifier_drop"])
    runs, _ = read_archive(record_direct(tmp_path / "two", {**rig_truth(SEED, NONE)[0], **hidden}, seed=SEED))
    js = diagnose(runs, load_parameters(), executor).to_json()
    named = [{f["cause"], *f["alternatives"]} for f in js["findings"]]
    assert len(js["findings"]) == 2, js["summary"]
    assert any("shaft_misalignment" in n for n in named) and any("rectifier_drop" in n for n in named)
    rectifier = next(f for f in js["findings"] if f["cause"] == "rectifier_drop")
    assert rectifier["parameters"]["rectifier_drop_v"] == pytest.approx(hidden["rectifier_drop_v"], rel=0.2)


def test_every_mechanism_of_the_cases_is_in_the_library():
    assert set(LISTED) <= set(MECHANISM_BY_ID) and "sensor_skew" in MECHANISM_BY_ID
