"""Physics invariants of the assembled model and the paper's trends."""

from __future__ import annotations

import numpy as np
import pytest

from model import Experiment, Hold, RoadProfile, Sine, simulate
from model.components import bulk_modulus, chamber, cylinder
from model.energy import stored_energy_change


def test_energy_audit_closes_over_whole_cycles(sine_run):
    audit = sine_run.summary()["energy_audit"]
    assert audit["input_j"] > 1000.0
    assert abs(audit["energy_balance_error"]) < 0.01
    # every loss the paper names is present and dissipative
    for name in ("loss_valves_j", "loss_hose_j", "loss_leakage_j", "loss_friction_j", "loss_copper_j"):
        assert audit["losses"][name] > 0.0, name


def test_energy_audit_detects_an_inconsistent_trajectory(sine_run, params):
    """The audit is a check, not an identity: scaling one flow's power breaks it."""
    sl = sine_run.window()
    ch = {k: v[sl].copy() for k, v in sine_run.channels.items()}
    from model.energy import audit

    ch["loss_leakage_w"] *= 1.05
    broken = audit(sine_run.time_s[sl], ch, sine_run.constants, params["j_t_kg_m2"], params["l_in_h"])
    assert abs(broken["energy_balance_error"]) > 0.005


def test_no_excitation_no_flow_no_speed(params):
    rest = _held(params)
    assert np.abs(rest.channels["speed_rad_s"]).max() < 1e-9
    assert np.abs(rest.channels["q_motor_m3_s"]).max() < 1e-9
    assert np.abs(rest.channels["current_a"]).max() < 1e-12
    # at rest the boosted return pressure acts on the rod's cross-section only
    c = rest_constants(params)
    np.testing.assert_allclose(rest.channels["force_n"], (c.p_return - c.p_atm) * (c.a_cap - c.a_rod))
    np.testing.assert_allclose(rest.channels["p_cap_pa"], c.p_return - c.p_atm)


def rest_constants(params):
    from model.system import build_constants

    return build_constants(params, 0.32, 20.0)


def _held(params):
    from model.simulator import Simulator

    sim = Simulator(params, 0.32)
    sim.set_load_ohm(20.0)
    n = 5000
    return sim.advance(np.zeros(n), np.zeros(n), np.zeros(n))


def test_open_circuit_carries_no_current(params):
    sol = simulate(params, Experiment("open_circuit", Sine(1.0, 0.025), None, 0.16, 6.0))
    assert np.all(sol.channels["current_a"] == 0.0)
    assert np.all(sol.channels["power_reg_w"] == 0.0)
    w = sol.channels["speed_rad_s"][sol.window()]
    np.testing.assert_allclose(sol.channels["voltage_v"][sol.window()], params["k_v"] * w)
    assert w.mean() > 50.0  # the unloaded shaft spins fast (Fig 6: 447-1698 rpm)


def _chamber_mass_error(sol, side: str) -> float:
    """Integrated net volume inflow minus the compressed volume V/beta dP (m3)."""
    from model.energy import _beta

    c = sol.constants
    sl = sol.window()
    t = sol.time_s[sl]
    ch = {k: v[sl] for k, v in sol.channels.items()}
    v = ch["velocity_m_s"]
    if side == "cap":
        q_net = c.a_cap * v - ch["q_cap_out_m3_s"] + ch["q_cap_in_m3_s"]
        p, vol = ch["p_cap_pa"] + c.p_atm, ch["v_cap_m3"]
    else:
        q_net = -c.a_rod * v - ch["q_rod_out_m3_s"] + ch["q_rod_in_m3_s"]
        p, vol = ch["p_rod_pa"] + c.p_atm, ch["v_rod_m3"]
    inflow = np.trapezoid(q_net, t)
    compliance = vol * p / _beta(p, c)  # dV = V/beta dP = (V P/beta) d(ln P), smooth in ln P
    compressed = np.sum(0.5 * (compliance[1:] + compliance[:-1]) * np.diff(np.log(p)))
    return inflow - compressed, np.trapezoid(ch["q_cap_out_m3_s"] + ch["q_rod_out_m3_s"], t)


@pytest.mark.parametrize("side", ["cap", "rod"])
def test_mass_is_conserved_in_the_chambers(sine_run, side):
    """Volume in = volume compressed, to the integrator's tolerance, converging with it."""
    error, throughput = _chamber_mass_error(sine_run, side)
    assert abs(error) < 2e-3 * throughput
    tight = simulate(sine_run_params(), Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 12.0), rtol=1e-5)
    tight_error, _ = _chamber_mass_error(tight, side)
    assert abs(tight_error) < 0.1 * abs(error)


def sine_run_params():
    from model import load_parameters

    return load_parameters()


def test_mass_is_conserved_around_the_circuit(sine_run):
    """Over whole periodic cycles the cylinder's delivery equals the motor's intake."""
    sl = sine_run.window()
    t, ch = sine_run.time_s[sl], {k: v[sl] for k, v in sine_run.channels.items()}
    delivered = np.trapezoid(ch["q_cap_out_m3_s"] + ch["q_rod_out_m3_s"], t)
    taken = np.trapezoid(ch["q_motor_m3_s"] + ch["q_acc_m3_s"], t)
    assert abs(delivered - taken) < 2e-3 * delivered


def test_power_falls_from_20_to_40_ohm(params, sine_run):
    at_40 = simulate(params, Experiment("sine", Sine(1.0, 0.025), 40.0, 0.32, 12.0)).summary()
    at_20 = sine_run.summary()
    assert at_40["mean_power_w"] < 0.8 * at_20["mean_power_w"]
    assert at_40["efficiency"] < at_20["efficiency"]


def test_peak_force_falls_with_accumulator_capacity(params):
    peaks = [simulate(params, Experiment("sine", Sine(1.0, 0.025), 20.0, v, 10.0)).summary()["peak_force_compression_n"]
             for v in (0.16, 0.32, 0.75)]
    assert peaks[0] > peaks[1] > peaks[2]
    assert 0.1 < 1 - peaks[2] / peaks[0] < 0.35  # the paper: about 20 %


def test_reaches_a_steady_periodic_state(sine_run):
    cycles = sine_run.cycles()
    last, before = cycles[-1], cycles[-2]
    for key in ("mean_power_w", "mean_speed_rad_s", "mean_p_line_pa"):
        assert abs(last[key] - before[key]) < 2e-3 * abs(last[key]), key
    assert cycles[0]["mean_p_line_pa"] < 0.9 * last["mean_p_line_pa"]  # it did start from rest


def test_pressures_stay_physical_in_the_refilling_chamber(sine_run):
    ch = sine_run.channels
    atm = sine_run.constants.p_atm
    assert (ch["p_cap_pa"] + atm).min() > 0.0
    assert (ch["p_rod_pa"] + atm).min() > 0.0
    # the refilling chamber sits below the return pressure by about the valve preload
    assert ch["p_cap_pa"].min() < 0.0


def test_offline_generator_follows_eq_29(params):
    w = 600 * 2 * np.pi / 60
    sol = simulate(params, Experiment("offline_generator", Hold(), 20.0, 0.16, 0.5, drive_speed_rad_s=w))
    i_steady = params["k_v"] * w / (params["r_in_ohm"] + 20.0)
    assert sol.channels["current_a"][-1] == pytest.approx(i_steady, rel=1e-4)
    assert sol.channels["voltage_v"][-1] == pytest.approx(20.0 * i_steady, rel=1e-4)
    assert np.all(np.isnan(sol.channels["p_motor_pa"]))


def test_road_profile_is_seeded_and_iso_scaled():
    a = RoadProfile("C", 20.0, seed=3).sample(np.linspace(0, 10, 20001))[0]
    b = RoadProfile("C", 20.0, seed=3).sample(np.linspace(0, 10, 20001))[0]
    c = RoadProfile("C", 20.0, seed=4).sample(np.linspace(0, 10, 20001))[0]
    d = RoadProfile("D", 20.0, seed=3).sample(np.linspace(0, 10, 20001))[0]
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.std(d) / np.std(a) == pytest.approx(2.0, rel=1e-6)  # class D has 4x the PSD
    assert 0.002 < np.std(a) < 0.03


def test_road_run_simulates(params):
    sol = simulate(params, Experiment("road", RoadProfile("C", 20.0, seed=1), 20.0, 0.32, 3.0))
    s = sol.summary()
    assert s["mean_power_w"] > 0.0
    assert abs(s["energy_balance_error"]) < 0.01


def test_stored_energy_of_a_still_rig_is_zero(params):
    rest = _held(params)
    from model.system import build_constants

    c = build_constants(params, 0.32, 20.0)
    stored = stored_energy_change(rest.channels, c, params["j_t_kg_m2"], params["l_in_h"])
    assert all(abs(v) < 1e-9 for v in stored.values())


@pytest.mark.parametrize("air_ratio", [0.0, 0.01])
def test_the_bulk_modulus_over_an_array_is_the_per_sample_one(params, air_ratio):
    """The energy audit's beta(P) over an array (Eqs 43-44) is the right-hand side's, sample
    by sample, exactly, from a refilling chamber's vapour-like pressures to the line's, on
    absolute and on gauge pressure (into a given array too)."""
    p = np.geomspace(1e2, 3e7, 5001)
    args = (params["beta_ref_pa"], params["p_ref_pa"], air_ratio, params["p_atm_pa"], params["n_air"])
    expected = np.array([bulk_modulus.effective(q, *args)[0] for q in p])
    assert np.array_equal(bulk_modulus.effective_array(p, *args), expected)
    on_gauge = np.array([bulk_modulus.effective_read(q, *args, 1.0)[0] for q in p])
    out = np.empty_like(p)
    assert bulk_modulus.effective_array(p, *args, 1.0, out) is out and np.array_equal(out, on_gauge)
    assert not np.array_equal(on_gauge, expected)
    assert expected[-1] > 1e9 and expected[0] < expected[-1] * 1e-3  # the law's range is exercised


def test_the_swept_flow_is_the_shrinking_chambers_area_times_the_speed(params):
    """Fig 18's Q_T: A_cap v in compression, A_rod |v| in extension, never negative, the
    array form the scalar law at each velocity."""
    v = np.random.default_rng(24).uniform(-0.3, 0.3, 101)
    v[:2] = 0.0, -0.0
    a_cap, a_rod = params["a_cap_m2"], params["a_rod_m2"]
    q = cylinder.swept_flow_array(v, a_cap, a_rod)
    assert np.array_equal(q, [cylinder.swept_flow(u, a_cap, a_rod) for u in v])
    assert np.allclose(q[v > 0], a_cap * v[v > 0], rtol=1e-15) and np.allclose(q[v < 0], a_rod * -v[v < 0], rtol=1e-15)
    assert q.min() == 0.0 and a_cap != a_rod


def test_a_chamber_at_vacuum_has_a_finite_rate():
    """A chamber drawn to vacuum (beta 0: V / beta infinite) still has the solved balance's
    rate, not NaN: the rig hung integrating an open tank's cavitating chamber when the rate
    was the balance's residual at a zero rate (infinity times zero)."""
    rate, d_dy, d_dq = chamber.log_pressure_rate(1e-9, 0.0, 0.0, 1e-6, 1e-4)
    assert (rate, d_dy, d_dq) == (0.0, 0.0, 0.0)
    assert chamber.volume_balance(1e-6, 1e-4, 0.0, 0.0) == 1e-6
    assert chamber.volume_balance(1e-6, 1e-4, 1e9, 2e5) == pytest.approx(1e-6 - 1e-4 / 1e9 * 2e5)
