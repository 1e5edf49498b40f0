"""The structural rig variants (issue 21; daq/sim/variants.py STRUCTURAL_CHOICES): at their
nominal values the kernel is main's to the bit, and each one moves the channels its law
says, by the amount its law says."""

from __future__ import annotations

import numpy as np
import pytest

from model import Experiment, Sine, load_parameters, simulate
from model.components import bulk_modulus, motor
from model.system import build_constants
from tests.kernel_reference import CONFIGURATIONS, PATH, kernel_outputs

RUN = Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 3.0)
"""The paper's load study point (mean motor pressure ~40 bar, the leakage's nominal point)."""
SETTLED_S = 2.0


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
def test_the_nominal_structure_is_mains_kernel_to_the_bit(name):
    """evaluate's rates, Jacobian, df/dt and parameter slopes, and every derived channel,
    at the states main's code was evaluated at (tests/kernel_reference.py), within 1e-12
    of each output's scale; the progressive opening's width moved, which the model's
    opening law (progressive = 0) never reads."""
    reference = np.load(PATH)
    for extra in ({}, {"valve_opening_width_pa": 1.0e5}):
        for key, value in kernel_outputs(name, extra).items():
            expected = reference[f"{name}/{key}"]
            if key == "fc":  # rows of SENSITIVE added since (v_c) come after the reference's
                value = value[:, :expected.shape[1]]
            assert np.array_equal(np.isnan(value), np.isnan(expected)), (name, key)
            scale = np.nanmax(np.abs(expected)) if np.isfinite(expected).any() else 1.0
            assert np.nanmax(np.abs(value - expected), initial=0.0) <= 1e-12 * scale, (name, key, extra)


def _settled(sol) -> dict[str, np.ndarray]:
    keep = sol.time_s >= SETTLED_S
    return {name: values[keep] for name, values in sol.channels.items()}


@pytest.fixture(scope="module")
def nominal_run():
    return _settled(simulate(load_parameters(), RUN, 2000.0))


def test_a_gas_volume_short_of_the_shell_stiffens_the_accumulator(nominal_run):
    """15 % of the shell not gas: the line's pressure ripple grows by nearly the gas's
    stiffening 1/(1 - 0.15) (the hose and the motor's leakage take a little of it), the
    accumulator's liquid swings less."""
    dead = 0.15
    run = _settled(simulate(load_parameters().with_values({"acc_gas_dead_fraction": dead}), RUN, 2000.0))
    ripple = np.ptp(run["p_acc_pa"]) / np.ptp(nominal_run["p_acc_pa"])
    assert 1.0 + 0.8 * dead / (1.0 - dead) < ripple <= 1.01 / (1.0 - dead)
    assert np.ptp(run["acc_liquid_m3"]) < np.ptp(nominal_run["acc_liquid_m3"])


def test_a_progressive_valve_opening_takes_a_share_of_its_width_off_the_delivery(nominal_run):
    """A poppet 76 % open 0.2 bar above cracking: while the cap-end valve delivers, the
    chamber sits above the line by more than the model's fully open valve needs, by a
    fraction of the width (at most the width: tanh(x/w) sqrt(x) reaches the fully open
    flow's sqrt(x0) within w of x0), and the valves dissipate more."""
    width = 0.2e5
    run = _settled(simulate(load_parameters().with_values({"valve_progressive_opening": 1.0,
                                                          "valve_opening_width_pa": width}), RUN, 2000.0))

    def delivery_drop(ch):
        delivering = ch["q_cap_out_m3_s"] > 2e-5
        return np.mean((ch["p_cap_pa"] - ch["p_acc_pa"])[delivering])

    extra = delivery_drop(run) - delivery_drop(nominal_run)
    assert 0.05 * width < extra < width
    assert np.mean(run["loss_valves_w"]) > 1.02 * np.mean(nominal_run["loss_valves_w"])


def test_boes_on_gauge_pressure_delays_the_chambers_compression_at_low_pressure():
    """The oil a fifth softer at 1 bar gauge: after the stroke reverses, the cap-end
    chamber takes more stroke to compress from its refilling pressure to the line's before
    its valve delivers, by the extra oil volume V int (1/beta_gauge - 1/beta_abs) dP over
    the piston area (within the refill valve's share of that stroke)."""
    rate = 10_000.0  # 0.03 mm of stroke per sample at the onset; the effect is ~0.1 mm
    onsets = {}
    for gauge in (0.0, 1.0):
        sol = simulate(load_parameters().with_values({"boes_on_gauge": gauge}), RUN, rate)
        ch, window = sol.channels, np.flatnonzero(sol.time_s >= SETTLED_S)
        reversal = window[np.argmin(ch["displacement_m"][window])]
        opens = reversal + np.argmax(ch["q_cap_out_m3_s"][reversal:] > 1e-6)
        onsets[gauge] = (ch["displacement_m"][opens] - ch["displacement_m"][reversal],
                         ch["p_cap_pa"][reversal], ch["p_acc_pa"][opens], ch["v_cap_m3"][reversal])
    _, p_from, p_to, volume = onsets[0.0]
    c = build_constants(load_parameters(), 0.32, 20.0)
    p = np.linspace(p_from, p_to, 20_001) + c.p_atm
    args = (c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air)
    extra_volume = volume * np.trapezoid(1.0 / bulk_modulus.effective_array(p, *args, gauge=1.0)
                                         - 1.0 / bulk_modulus.effective_array(p, *args), p)
    expected = extra_volume / c.a_cap
    assert 0.6 * expected < onsets[1.0][0] - onsets[0.0][0] < 1.2 * expected


@pytest.mark.parametrize("load_ohm", [20.0, 40.0])
def test_a_turbulent_leakage_share_leaks_the_same_at_the_nominal_point_and_more_below_it(nominal_run, load_ohm):
    """Half the leakage at 40 bar turbulent: at 20 ohm (mean motor pressure ~40 bar, the
    nominal point) the motor leaks as before; at 40 ohm (~32 bar) more, by the law's mean
    ratio l(dp)/dp over the model's own drops."""
    share = 0.5
    run_40 = Experiment("sine", Sine(1.0, 0.025), load_ohm, 0.32, 3.0)
    nominal = nominal_run if load_ohm == 20.0 else _settled(simulate(load_parameters(), run_40, 2000.0))
    run = _settled(simulate(load_parameters().with_values({"leak_turbulent_share": share}), run_40, 2000.0))
    c = build_constants(load_parameters(), 0.32, load_ohm)
    dp = nominal["q_leak_m3_s"] / c.k_lk
    law = np.array([motor.leakage_shape(d, share, c.dp_nom)[0] for d in dp])
    expected = np.mean(law) / np.mean(dp)
    ratio = np.mean(run["q_leak_m3_s"]) / np.mean(nominal["q_leak_m3_s"])
    assert ratio == pytest.approx(expected, abs=0.02)
    if load_ohm == 20.0:
        assert ratio == pytest.approx(1.0, abs=0.02)
    else:
        assert ratio > 1.03
