"""Numerics: the analytic Jacobian, the regularised laws, determinism and cost budgets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import Experiment, Sine, load_parameters, simulate
from model.components.check_valve import check_valve_flow
from model.components.orifice import orifice_flow
from model.system import N_STATES, build_constants, evaluate


def _eval(y, x, v, a, c):
    f, jac, ft = np.empty(N_STATES), np.empty((N_STATES, N_STATES)), np.empty(N_STATES)
    evaluate(y, x, v, a, c, f, jac, ft)
    return f, jac, ft


RIG_VARIANT_TERMS = {"p_cv_refill_pa": 0.0, "precharge_band_below": 0.5, "node_includes_accumulator_liquid": 1.0,
                     "hose_loss_on_delivery": 1.0, "return_gauge_pa": 0.0}
"""The rig variants' readings of the open choices (docs/model.md, Rig variants)."""
STRUCTURE_TERMS = {"valve_progressive_opening": 1.0, "valve_opening_width_pa": 0.2e5, "boes_on_gauge": 1.0,
                   "acc_gas_dead_fraction": 0.15, "leak_turbulent_share": 0.5}
"""The structural rig variants, each on (daq/sim/variants.py STRUCTURAL_CHOICES)."""
HALF_STRUCTURE = {"valve_progressive_opening": 0.5, "valve_opening_width_pa": 0.05e5, "boes_on_gauge": 0.5,
                  "leak_turbulent_share": 1.0}
"""Their laws blended with the model's (a share between 0 and 1), the leakage all turbulent."""


@pytest.mark.parametrize("variant", [{}, RIG_VARIANT_TERMS, STRUCTURE_TERMS, {**RIG_VARIANT_TERMS, **HALF_STRUCTURE}],
                         ids=["nominal", "variant", "structure", "variant-half-structure"])
@pytest.mark.parametrize("seed", range(6))
def test_analytic_jacobian_matches_finite_differences(params, seed, variant):
    rng = np.random.default_rng(seed)
    p = params.with_values({"coulomb_torque_nm": 0.3, "rectifier_drop_v": 1.0, "air_ratio": 0.01,
                            "back_pressure_pa": 2e5, "back_pressure_pa_s_m3": 1e9,
                            "leak_speed_m3_s_pa_rad": 1e-14, "quadratic_drag_nm_s2_rad2": 1e-5, **variant})
    c = build_constants(p, 0.32, 20.0)
    pressures = rng.uniform(0.5e5, 60e5, 4)
    y = np.r_[np.log(pressures), rng.uniform(20, 150), rng.uniform(0.2, 5)]
    x, v, a = rng.uniform(-0.02, 0.02), rng.uniform(-0.15, 0.15), rng.uniform(-1, 1)
    f, jac, ft = _eval(y, x, v, a, c)
    for j in range(N_STATES):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        numeric = (_eval(yp, x, v, a, c)[0] - _eval(ym, x, v, a, c)[0]) / (2 * h)
        scale = np.abs(jac).max(axis=1) + 1e-9
        np.testing.assert_allclose(jac[:, j] / scale, numeric / scale, atol=1e-5, err_msg=f"column {j}")
    # df/dt through the excitation: x' = v, v' = a
    h = 1e-7
    numeric_t = (_eval(y, x + v * h, v + a * h, a, c)[0] - _eval(y, x - v * h, v - a * h, a, c)[0]) / (2 * h)
    np.testing.assert_allclose(ft, numeric_t, rtol=1e-4, atol=1e-6 * np.abs(f).max())
    rates = np.empty(N_STATES)
    evaluate(y, x, v, a, c, rates, None, None)  # the rates alone, as a Rosenbrock stage asks
    assert np.array_equal(rates, f)


@pytest.mark.parametrize("progressive", [0.0, 1.0], ids=["model", "progressive"])
def test_check_valve_opens_continuously_and_smoothly(progressive):
    gain, p_cv, p_t, leak, width = 1.3e-6, 0.7e5, 1e3, 1e-13, 0.2e5

    def flow(dp):
        return check_valve_flow(dp, gain, p_cv, p_t, leak, progressive, width)

    for edge in (p_cv, p_cv + p_t, p_cv + width):  # cracking, the end of the smooth opening, the poppet's width
        lo, hi = flow(edge - 1e-3), flow(edge + 1e-3)
        assert abs(hi[0] - lo[0]) < 1e-9
        assert abs(hi[1] - lo[1]) < 1e-3 * max(abs(hi[1]), 1e-11)  # the open slope starts at O(1e-3 Pa) x gain/w/sqrt(p_t)
    closed = flow(0.5 * p_cv)
    assert closed[0] == pytest.approx(leak * 0.5 * p_cv)
    reverse = flow(-10e5)
    assert reverse[0] == pytest.approx(-leak * 10e5)
    wide = flow(p_cv + 5e5)[0]
    assert wide == pytest.approx(gain * math.sqrt(5e5) + leak * (p_cv + 5e5), rel=1e-5)  # turbulent law above
    at_width = flow(p_cv + width)[0] - leak * (p_cv + width)
    open_share = math.tanh(1.0) if progressive else 1.0  # the poppet 76 % open at its width
    assert at_width == pytest.approx(open_share * gain * math.sqrt(width), rel=1e-3)  # (p_t/w)^2/4 off the root


def test_orifice_is_laminar_near_zero_and_turbulent_far_from_it():
    gain, p_t = 4e-6, 1e3
    q0, slope0 = orifice_flow(0.0, gain, p_t)
    assert q0 == 0.0 and slope0 == pytest.approx(gain / math.sqrt(p_t))
    assert orifice_flow(-2e5, gain, p_t)[0] == pytest.approx(-orifice_flow(2e5, gain, p_t)[0])
    assert orifice_flow(2e5, gain, p_t)[0] == pytest.approx(gain * math.sqrt(2e5), rel=1e-4)


def test_small_excitation_near_cracking_does_not_chatter(params):
    """A 1 mm stroke keeps the valves near their cracking pressure all cycle long."""
    sol = simulate(params, Experiment("sine", Sine(1.0, 0.001), 20.0, 0.32, 3.0))
    assert sol.stats["rejected_steps"] < 0.2 * sol.stats["steps"]
    assert sol.stats["rhs_evaluations"] < 30_000  # ~ 3 per step; steps stay long
    assert np.all(np.isfinite(sol.channels["p_cap_pa"]))


def test_deterministic(params):
    e = Experiment("sine", Sine(1.0, 0.02), 11.0, 0.16, 2.0)
    a, b = simulate(params, e), simulate(params, e)
    np.testing.assert_array_equal(a.channels["p_motor_pa"], b.channels["p_motor_pa"])
    assert a.stats == b.stats


def test_cost_budget_per_simulated_second(sine_run):
    """Speed guard without clocks: right-hand-side and Jacobian evaluations per second
    of the paper's 1 Hz run (bench/simulate.py measures the time)."""
    seconds = sine_run.time_s[-1]
    assert sine_run.stats["rhs_evaluations"] / seconds < 3_000
    assert sine_run.stats["jacobian_evaluations"] / seconds < 1_500


def test_output_is_sampled_at_10_khz_by_default(sine_run):
    dt = np.diff(sine_run.time_s)
    assert dt == pytest.approx(np.full_like(dt, 1e-4))


def test_a_nan_rate_raises_instead_of_stepping_without_end():
    """A law with no value at the state (here J_t NaN) makes every step's error NaN: the
    integrator rejects it as too long and, NaN still at 1e-12 s, raises; before, the step
    shrank to NaN and the loop never ended (the simulated rig hung)."""
    from model.rosenbrock import N_STATS, integrate
    from model.simulator import DEFAULT_MAX_STEP_S, DEFAULT_RTOL
    from model.system import N_STATES, STATE_NOMINALS, build_constants, initial_state

    c = build_constants(load_parameters(), 0.32, 20.0)._replace(j_t=float("nan"))
    t = np.arange(101) / 1000.0
    xs, vs, accs = 0.02 * np.sin(6.28 * t), 0.12 * np.cos(6.28 * t), np.zeros(t.size)
    states = np.empty((N_STATES, t.size))
    y = initial_state(c)
    states[:, 0] = y
    with pytest.raises(FloatingPointError, match="NaN"):
        integrate(y, 0.0, 1e-3, xs, vs, accs, c, DEFAULT_RTOL, 1e-5, DEFAULT_MAX_STEP_S, STATE_NOMINALS, states,
                  np.zeros(N_STATS, dtype=np.int64))
