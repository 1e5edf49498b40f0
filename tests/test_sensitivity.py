"""The exact sensitivities (model/sensitivity.py, model/rosenbrock.py, evaluate's fc)
against finite differences: the rates' slopes in every constant of system.SENSITIVE at
random states, and the compared channels' slopes of a measured run in every calibrated and
mechanism parameter against central differences of whole simulations at a tight tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import Experiment, Sine, load_parameters, simulate
from model.comparison import prediction
from model.comparison.grid import prepare
from model.comparison.measured_run import MeasuredRun
from model.comparison.prediction import predict, predict_with_sensitivities
from model.diagnosis.fitting import FitTask, Jacobian, _Objective, fitted_parameters
from model.mechanisms import MECHANISMS, calibration_parameters
from model.sensitivity import NotDifferentiable, constant_slopes, perturbed
from model.system import N_SENSITIVE, N_STATES, SENSITIVE, build_constants, constant, evaluate, with_constant

EXERCISED = {"air_ratio": 0.004, "coulomb_torque_nm": 0.15, "rectifier_drop_v": 0.6, "valve_leak_m3_s_pa": 2e-13,
             "back_pressure_pa": 0.3e5, "back_pressure_pa_s_m3": 2e9, "leak_speed_m3_s_pa_rad": 2e-14,
             "quadratic_drag_nm_s2_rad2": 1e-5, "p_cv_refill_pa": 0.2e5, "precharge_band_below": 0.25,
             "p_precharge_gauge_pa": 45e5, "precharge_band_pa": 2e5, "acc_gas_dead_fraction": 0.05}
"""A rig where every parameter's law is active (at 0 a Coulomb torque's or drop's tanh is not evaluated;
the line crosses the pre-charge, so the switch-on band matters)."""
READINGS = ({"hose_loss_on_delivery": 0.0, "node_includes_accumulator_liquid": 0.0},
            {"hose_loss_on_delivery": 1.0, "node_includes_accumulator_liquid": 1.0})
STRUCTURE = {"valve_progressive_opening": 1.0, "valve_opening_width_pa": 0.2e5, "boes_on_gauge": 1.0,
             "acc_gas_dead_fraction": 0.15, "leak_turbulent_share": 0.5}
"""The structural rig variants on (daq/sim/variants.py STRUCTURAL_CHOICES): the calibrated
and mechanism parameters' slopes must hold in a rig that has them."""


@pytest.mark.parametrize("readings", [*READINGS, {**READINGS[1], **STRUCTURE}], ids=["nominal", "printed", "structure"])
def test_the_rates_slopes_in_the_constants_are_their_central_differences(readings):
    c = build_constants(load_parameters().with_values({**EXERCISED, **readings}), 0.16, 20.0)
    rng = np.random.default_rng(7)
    worst = dict.fromkeys(SENSITIVE, 0.0)
    for _ in range(200):
        p_acc = rng.uniform(c.p_pc - c.band, c.p_pc + 2.0 * c.band) if rng.random() < 0.5 else rng.uniform(1e5, 60e5)
        y = np.array([*np.log([rng.uniform(0.3e5, 60e5), rng.uniform(0.3e5, 60e5), rng.uniform(1e5, 60e5), p_acc]),
                      rng.uniform(-20.0, 150.0), rng.uniform(-1.0, 8.0)])
        x, v, a = rng.uniform(-0.02, 0.02), rng.uniform(-0.2, 0.2), rng.uniform(-5.0, 5.0)
        f, fc = np.empty(N_STATES), np.empty((N_SENSITIVE, N_STATES))
        evaluate(y, x, v, a, c, f, np.empty((N_STATES, N_STATES)), np.empty(N_STATES), fc)
        for j, name in enumerate(SENSITIVE):
            h = 1e-6 * abs(constant(c, name))
            up, down = np.empty(N_STATES), np.empty(N_STATES)
            evaluate(y, x, v, a, with_constant(c, name, constant(c, name) + h), up, None, None)
            evaluate(y, x, v, a, with_constant(c, name, constant(c, name) - h), down, None, None)
            fd = (up - down) / (2.0 * h)
            scale = np.abs(fd) + np.abs(fc[j]) + 1e-6 * np.abs(f) / abs(constant(c, name)) + 1e-300
            worst[name] = max(worst[name], float(np.max(np.abs(fd - fc[j]) / scale)))
    assert all(constant(c, n) != 0.0 for n in SENSITIVE)  # every constant stepped relative to itself
    assert max(worst.values()) < 1e-3, worst


def _measured_run(structure: dict[str, float] | None = None) -> MeasuredRun:
    """A 1 s sine run of the exercised rig at 2 kHz, as a recording without noise: the
    model's channels, started from its own state at 0.2 s (a recording begins mid-motion)."""
    truth = load_parameters().with_values({**EXERCISED, **(structure or {})})
    sol = simulate(truth, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.16, 1.2), 2000.0)
    keep = sol.time_s >= 0.2
    channels = {c: sol.channels[c][keep] for c in ("displacement_m", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa",
                                                    "p_motor_pa", "speed_rad_s", "voltage_v", "current_a")}
    return MeasuredRun("sens", "sine", sol.time_s[keep] - 0.2, channels, 2000.0, 20.0, 0.16, 1.0, 0.025)


def every_fitted_parameter():
    nominal = load_parameters()
    free = list(calibration_parameters(nominal))
    for m in MECHANISMS:
        free += [p for p in m.parameters if not p.name.startswith("skew_")]
    return free


def test_every_calibrated_and_mechanism_parameter_has_analytic_slopes():
    nominal = load_parameters()
    for p in every_fitted_parameter():
        for rig in (nominal, nominal.with_values(STRUCTURE)):
            constant_slopes(perturbed(rig, [p.name], [p.scale], 0.16, 20.0))  # raises NotDifferentiable
    with pytest.raises(NotDifferentiable, match="d_m_m3_rev"):
        constant_slopes(perturbed(nominal, ["d_m_m3_rev"], [1e-6], 0.16, 20.0))


@pytest.mark.parametrize("structure", [{}, pytest.param(STRUCTURE, marks=pytest.mark.slow)],
                         ids=["model", "structure"])
def test_the_channels_slopes_are_the_central_differences_of_whole_simulations(monkeypatch, structure):
    """Every calibrated and mechanism parameter: the sensitivities against central
    differences of simulations at a tolerance of 1e-8, a step of 1e-4 of the parameter's
    scale (small enough for the response's curvature, large enough for the integrator's
    error), as the relative L2 error over the compared samples of each channel that moves.
    The sensitivities are integrated at 1e-7: they are not error-controlled (the states'
    steps are), so they converge with the tolerance (on this rig, which cavitates, J_t's
    and the switch-on band's errors on p_cap are 2-3e-3 at the fits' 1e-5, 3e-4 at 1e-7,
    4e-6 at 1e-9). With the structural variants on, in the run and the model alike."""
    run = prepare(_measured_run(structure))
    params = load_parameters().with_values({**EXERCISED, **structure})
    free = every_fitted_parameter()
    monkeypatch.setattr(prediction, "RTOL", 1e-7)
    _, slopes = predict_with_sensitivities(params, run, [p.name for p in free], [p.scale for p in free])
    monkeypatch.setattr(prediction, "RTOL", 1e-8)
    errors = {}
    for p in free:
        h = 1e-4 * max(abs(params[p.name]), p.scale)
        up, down = (predict(params.with_values({p.name: params[p.name] + s}), run) for s in (h, -h))
        for c in run.channels:
            fd = (up[c] - down[c])[run.index] / (2.0 * h)
            an = slopes[p.name][c][run.index]
            moves = np.linalg.norm(fd) * p.scale / run.scale[c] / math.sqrt(fd.size)
            if moves > 1e-4:  # the channel moves by 1e-4 of its range per scale of the parameter
                errors[(p.name, c)] = float(np.linalg.norm(fd - an) / np.linalg.norm(fd))
    assert {name for name, _ in errors} == {p.name for p in free}, "a parameter moves no channel"
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] < 5e-3, (worst, errors[worst])


def test_a_skews_column_is_the_predictions_slope_in_time():
    """The objective's exact Jacobian has the skew's column of a difference of its residuals."""
    run = prepare(_measured_run())
    nominal = load_parameters().with_values(EXERCISED)
    task = FitTask(("sensor_skew",), nominal, (run,), ())
    free = fitted_parameters(task.mechanisms, task.train)
    objective = _Objective(nominal, task.train, task.mechanisms, free, {}, Jacobian.SENSITIVITIES)
    u = np.array([0.3e-3 / p.scale for p in free])
    jac = np.empty((u.size, objective.rows))
    objective.jacobian(u, np.full(u.size, np.inf), jac)
    jac = jac.T
    for i in range(u.size):
        h = 1e-3 * max(abs(u[i]), 1.0) * 1e-2
        moved = u.copy()
        moved[i] += h
        fd = (objective.residuals(moved) - objective.residuals(u)) / h
        assert np.linalg.norm(jac[:, i] - fd) <= 1e-2 * np.linalg.norm(fd)
