"""The simulated rig is not the model, and is reproducible to the sample (issue 9).

Runs go through `regen run`'s code path (campaign/execution/execute.py) on the simulated
rig over python-can's virtual bus into HDF5 run files.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from campaign.execution.execute import run_campaign
from campaign.execution.sim_options import rig_truth
from campaign.planning.spec import CampaignError, load_campaign
from daq.runfile import RunFile
from daq.sim.variants import (
    HIDDEN_MECHANISMS,
    STRUCTURAL_RANGES,
    VARIANT_RANGES,
    draw_mechanisms,
    draw_variant,
)
from model import Experiment, Sine, load_parameters, simulate

HEADER = """\
name = "variants"
sample_rate_hz = 1000
settle_s = {settle_s}
record_s = {record_s}
manual_step_s = 60

[limits]
generator_speed_max_rad_s = 260   # open circuit at 1.5 Hz/25 mm peaks at ~230 rad/s, above Table 1's 215

[bus]
interface = "virtual"
channel = "regen-variants"

[simulated_rig]
noise_counts = 2.0
frame_loss = 0.01
{simulated_rig}
"""
EVERY_KIND = """
[[blocks]]
name = "sweep"
kind = "sweep"
excitations = [{ frequency_hz = 1.0, amplitude_m = 0.025 }]
load_ohm = [20]
accumulator_l = [0.32]

[[blocks]]
name = "open"
kind = "open_circuit"
excitations = [{ frequency_hz = 1.5, amplitude_m = 0.025 }]
accumulator_l = [0.32]

[[blocks]]
name = "offline"
kind = "offline_generator"
drive_speed_rpm = [600]
load_ohm = [20]
"""
RANDOM_RIG = """\
variant = "random"
seed = 5

[simulated_rig.truth]
p_cv_refill_pa = 12345.678
"""
PINNED = 12345.678
"""The inline truth value: distinctive, so a search of the run files finds any copy of it."""


def write_campaign(tmp_path, simulated_rig: str, blocks: str, settle_s: float, record_s: float):
    path = tmp_path / "variants.toml"
    path.write_text(HEADER.format(settle_s=settle_s, record_s=record_s, simulated_rig=simulated_rig) + blocks)
    return path


def datasets(path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path) as h5:
        h5.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def texts_of(path) -> list[str]:
    """Every attribute and every text-like dataset of an HDF5 file, as text."""
    found = []
    with h5py.File(path) as h5:
        def visit(name, obj):
            found.extend(f"{key}={value!r}" for key, value in obj.attrs.items())
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "OSUV":
                found.append(repr(obj[()]))
        found.extend(f"{key}={value!r}" for key, value in h5.attrs.items())
        h5.visititems(visit)
    return found


def test_draw_variant_is_deterministic_per_seed_and_within_its_ranges():
    nominal = load_parameters()
    draws = [draw_variant(seed) for seed in range(12)]
    assert draws[3] == draw_variant(3)
    assert len({tuple(d.values()) for d in draws}) == len(draws)
    for drawn in draws:
        assert set(drawn) == set(VARIANT_RANGES)
        nominal.with_values(drawn)  # every value inside the parameter set's own range
        for name, value in drawn.items():
            r = VARIANT_RANGES[name]
            assert r.low <= value <= r.high and (not r.choices or value in r.choices)
    subset = draw_variant(3, names=["return_gauge_pa", "hose_loss_on_delivery"])
    assert subset == {k: draws[3][k] for k in ("return_gauge_pa", "hose_loss_on_delivery")}
    assert set(draw_variant(3, mechanisms=False)).isdisjoint(
        {r.name for r in VARIANT_RANGES.values() if r.mechanism})


def test_structural_differences_are_drawn_from_a_stream_of_their_own():
    """With structure the draw adds every STRUCTURAL_CHOICES row, within its range and the
    parameter set's, deterministic per seed, and leaves every other value as drawn without
    it (the draws of existing seeds do not change); the nominal set has none of them."""
    nominal = load_parameters()
    assert all(nominal[name] == 0.0 for name in STRUCTURAL_RANGES if not name.endswith("_pa"))
    assert set(STRUCTURAL_RANGES).isdisjoint(VARIANT_RANGES)
    draws = [draw_variant(seed, structure=True) for seed in range(12)]
    assert draws[4] == draw_variant(4, structure=True)
    for seed, drawn in enumerate(draws):
        assert {k: v for k, v in drawn.items() if k not in STRUCTURAL_RANGES} == draw_variant(seed)
        assert set(drawn) == set(VARIANT_RANGES) | set(STRUCTURAL_RANGES)
        nominal.with_values(drawn)
        for name, r in STRUCTURAL_RANGES.items():
            assert r.low <= drawn[name] <= r.high and (not r.choices or drawn[name] in r.choices)
    structures = [tuple(d[name] for name in STRUCTURAL_RANGES) for d in draws]
    assert len(set(structures)) == len(draws)
    for name, r in STRUCTURAL_RANGES.items():  # each switch both ways over the seeds
        assert not r.choices or {d[name] for d in draws} == set(r.choices), name
    assert draw_variant(4, mechanisms=False, structure=True, names=["boes_on_gauge"]) == {
        "boes_on_gauge": draws[4]["boes_on_gauge"]}
    with pytest.raises(ValueError, match="boes_on_gauge"):
        draw_variant(4, names=["boes_on_gauge"])  # without structure it is no variant parameter


def test_a_campaign_asks_for_the_structural_rig_by_name(tmp_path):
    spec = write_campaign(tmp_path, 'variant = "random-structural"\nseed = 3\n', EVERY_KIND, 1, 1)
    cfg = load_campaign(spec).simulated_rig
    assert cfg.variant == "random-structural"
    truth = rig_truth(cfg)
    assert {name: truth[name] for name in draw_variant(3, structure=True)} == draw_variant(3, structure=True)
    spec.write_text(spec.read_text().replace("random-structural", "random-structure"))
    assert "random-structural" in str(pytest.raises(CampaignError, load_campaign, spec).value)


def test_hidden_mechanisms_are_clearly_present():
    both = draw_mechanisms(4, ["shaft_misalignment", "accumulator_precharge"])
    assert both["coulomb_torque_nm"] >= 0.05 and both["p_precharge_gauge_pa"] <= 16e5
    assert draw_mechanisms(4, ["shaft_misalignment"]) == {"coulomb_torque_nm": both["coulomb_torque_nm"]}
    assert set(HIDDEN_MECHANISMS) == {r.mechanism for r in VARIANT_RANGES.values() if r.mechanism}
    with pytest.raises(ValueError, match="measurement"):
        draw_mechanisms(4, ["sensor_skew"])


def test_the_truth_in_a_campaign_is_checked_by_name(tmp_path):
    bad = write_campaign(tmp_path, "[simulated_rig.truth]\nretrun_gauge_pa = 0.0\n", EVERY_KIND, 1.0, 1.0)
    with pytest.raises(CampaignError) as error:
        load_campaign(bad)
    assert error.value.field == "simulated_rig.truth.retrun_gauge_pa" and "return_gauge_pa" in str(error.value)
    bad.write_text(bad.read_text().replace('retrun_gauge_pa = 0.0', 'return_gauge_pa = 1e9'))
    assert "out of range" in str(pytest.raises(CampaignError, load_campaign, bad).value)
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text('[j_t_kg_m2]\nvalue = 0.03\nunit = "kg*m2"\n')
    good = write_campaign(tmp_path, 'variant = "random"\nseed = 2\ntruth = "rig.toml"\nrtol = 1e-7\n', EVERY_KIND, 1, 1)
    cfg = load_campaign(good).simulated_rig
    assert (cfg.variant, cfg.seed, cfg.truth_file, cfg.rtol) == ("random", 2, rig_file, 1e-7)
    good.write_text(good.read_text().replace('"random"', '"randon"'))
    assert "random" in str(pytest.raises(CampaignError, load_campaign, good).value)


@pytest.mark.slow
def test_same_campaign_and_seed_record_the_same_samples_and_never_the_truth(tmp_path):
    spec = write_campaign(tmp_path, RANDOM_RIG, EVERY_KIND, settle_s=3.0, record_s=1.0)
    first, second = (run_campaign(spec, tmp_path / name).root for name in ("a", "b"))
    runs = sorted(p.name for p in first.glob("*.h5"))
    assert len(runs) == 3 and runs == sorted(p.name for p in second.glob("*.h5"))
    for name in runs:
        a, b = datasets(first / name), datasets(second / name)
        recorded = [key for key in a if key.startswith("channels/")] + ["seq", "gaps"]
        assert len(recorded) >= 11
        for key in recorded:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{name}: {key}")

    truth = {**draw_variant(5), "p_cv_refill_pa": PINNED}
    nominal = load_parameters().values()
    secrets = {f"{v!r}" for k, v in truth.items() if v != nominal[k] and v not in (0.0, 0.5, 1.0)}
    secrets |= {f"{v:.6g}" for k, v in truth.items() if v != nominal[k] and v not in (0.0, 0.5, 1.0)}
    secrets.add("simulated_rig.truth]")
    for path in [*first.glob("*.h5"), first / "campaign.toml", first / "parameters.toml"]:
        text = "\n".join(texts_of(path)) if path.suffix == ".h5" else path.read_text()
        assert not [s for s in secrets if s in text], path.name
    run = RunFile(first / runs[0])
    assert run.rig == {"simulated": True, "variant": "random", "seed": 5}
    assert load_parameters().to_toml() == (first / "parameters.toml").read_text()


def test_an_open_tank_cavitates_the_refilling_chamber_and_slows_the_shaft(tmp_path):
    """P_r = 0 gauge (an open tank) at open circuit, 1.5 Hz, 25 mm: the 0.7 bar refill
    valves cannot feed the rod-end chamber from 1 atm, so it falls to vacuum, fills late,
    and the delivery (and the shaft) fall short of the nominal model's."""
    blocks = EVERY_KIND[EVERY_KIND.index('[[blocks]]\nname = "open"'):EVERY_KIND.index('[[blocks]]\nname = "offline"')]
    spec = write_campaign(tmp_path, "[simulated_rig.truth]\nreturn_gauge_pa = 0.0\n", blocks, 5.0, 2.0)
    archive = run_campaign(spec, tmp_path / "open-tank").root
    run = RunFile(next(archive.glob("*.h5")))
    p_rod, speed = run.channel("p_rod_pa"), run.channel("speed_rad_s")  # NaN where frames were lost

    settle_s, record_s, move_s = 5.0, 2.0, math.pi * 0.025 / (2 * 0.02)  # the rig first moves to -A
    predicted = simulate(load_parameters(), Experiment("open_circuit", Sine(1.5, 0.025), None, 0.32,
                                                       settle_s + record_s - move_s), sample_rate_hz=1000, rtol=1e-6)
    window = predicted.time_s >= settle_s - move_s
    predicted_p_rod, predicted_speed = predicted.channels["p_rod_pa"][window], predicted.channels["speed_rad_s"][window]

    vacuum_pa = -101325.0
    assert np.nanmin(p_rod) < vacuum_pa + 5e3 < np.min(predicted_p_rod)  # near zero absolute (the ADC's floor)
    assert np.nanmean(p_rod < vacuum_pa + 10e3) > 0.05
    assert np.nanmean(speed) < 0.96 * np.mean(predicted_speed)
