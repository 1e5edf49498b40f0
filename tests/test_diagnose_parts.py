"""The diagnosis's parts on small, known inputs: split, noise, significance, sparse
regression, the mechanism library and its confounded sets, a fit's finite-difference step,
and the executor (local processes and a real Dask LocalCluster with process workers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import Experiment, Sine, load_parameters, simulate
from model.comparison.grid import PreparedRun, prepare
from model.comparison.measured_run import MeasuredRun
from model.comparison.noise import noise_std
from model.diagnosis.balances import TERMS, BalanceData
from model.diagnosis.fitting import FitTask, fit
from model.diagnosis.significance import compare, units
from model.diagnosis.sparse import sparse_fit
from model.diagnosis.split import SplitError, split_runs
from model.executor import Counted, executor_for
from model.mechanisms import (
    CONFOUNDED,
    MECHANISM_BY_ID,
    MECHANISMS,
    Extension,
    confounded_with,
    skew_name,
)
from model.parameters import ParameterSet
from model.vocabulary import COMPARED_CHANNELS


def _run(run_id: str, load: float | None, acc: float) -> MeasuredRun:
    t = np.arange(200) / 1000.0
    return MeasuredRun(run_id, "sine", t, {"displacement_m": np.zeros_like(t)}, 1000.0, load, acc, 1.0, 0.025)


def test_split_holds_out_the_median_level_of_the_most_varied_condition():
    runs = [_run(f"r{load}_{a}", load, a) for load in (11.0, 20.0, 30.0, 40.0) for a in (0.16, 0.5)]
    split = split_runs(runs, train_fraction=0.7)
    assert split.condition == "load_ohm" and split.held_out_levels == (30.0,)
    assert sorted(split.held_out) == ["r30.0_0.16", "r30.0_0.5"]
    assert len(split.train) == 6 and "30" in split.rule


def test_split_explicit_hold_out_and_open_circuit_level():
    runs = [_run("a", 20.0, 0.16), _run("b", None, 0.16), _run("c", 40.0, 0.16)]
    split = split_runs(runs, hold_out={"load_ohm": [None]})
    assert split.held_out == ("b",) and split.train == ("a", "c") and "open circuit" in split.rule


@pytest.mark.parametrize("hold_out, fragment", [
    ({"load_ohm": [99.0]}, "no run has that level"),
    ({"accumulator_l": [0.16]}, "leaves 0 training"),
    ({"loads": [20.0]}, "unknown condition"),
])
def test_split_refuses_a_hold_out_that_cannot_work(hold_out, fragment):
    runs = [_run("a", 20.0, 0.16), _run("c", 40.0, 0.16)]
    with pytest.raises(SplitError, match=fragment):
        split_runs(runs, hold_out=hold_out)


def test_split_without_varying_conditions_holds_out_runs_and_says_so():
    split = split_runs([_run(f"r{i}", 20.0, 0.32) for i in range(6)], train_fraction=0.7)
    assert split.condition is None and len(split.held_out) == 2 and "no condition varies" in split.rule


def test_noise_estimate_sees_white_noise_through_a_smooth_signal_and_its_quantisation():
    rng = np.random.default_rng(1)
    t = np.arange(40_000) / 10_000.0
    signal = 40e5 + 10e5 * np.sin(2 * np.pi * t) + 20e5 * (np.sin(2 * np.pi * 1.0 * t) > 0.99)
    step = 1526.0
    noisy = np.round((signal + rng.normal(0, 5000.0, t.size)) / step) * step
    assert noise_std(noisy, step) == pytest.approx(math.hypot(5000.0, step / math.sqrt(12)), rel=0.05)
    quiet = np.round(signal / step) * step
    assert noise_std(quiet, step) == pytest.approx(step / math.sqrt(12), rel=0.05)


def _prepared(measured: np.ndarray, sigma: float) -> PreparedRun:
    n = measured.size
    return PreparedRun("r", "sine", 20.0, 0.32, 1.0, 0.025, 1000.0, (np.zeros(n),) * 3, {}, np.arange(n),
                       {"speed_rad_s": measured}, {"speed_rad_s": sigma}, {"speed_rad_s": float(np.ptp(measured))})


def test_significance_separates_a_real_improvement_from_fitted_noise():
    rng = np.random.default_rng(2)
    t = np.arange(3000) / 1000.0
    truth = 100 + 20 * np.sin(2 * np.pi * t)
    run = _prepared(truth + rng.normal(0, 0.05, t.size), 0.05)
    nominal = {"r": {"speed_rad_s": truth - 1.0}}
    better = compare([run], nominal, {"r": {"speed_rad_s": truth}})
    assert better.significant(7) and better.relative_gain > 0.99 and better.z > 100
    wiggle = truth - 1.0 + 0.01 * rng.normal(size=t.size)
    assert not compare([run], nominal, {"r": {"speed_rad_s": wiggle}}).significant(7)
    tiny = compare([run], nominal, {"r": {"speed_rad_s": truth - 0.999}})
    assert tiny.p_noise < 0.01 and tiny.p_units < 0.05 and not tiny.significant(1)  # beats both, but irrelevant


def test_significance_against_discrepancy_needs_the_gain_on_most_held_out_strokes():
    rng = np.random.default_rng(4)
    t = np.arange(8000) / 1000.0
    truth = 100 + 20 * np.sin(2 * np.pi * t)
    run = _prepared(truth + rng.normal(0, 0.05, t.size), 0.05)
    assert [u.stop - u.start for u in units(run)] == [500] * 16  # strokes of the 1 Hz excitation
    form_error = 0.5 * np.sin(2 * np.pi * 0.5 * t)  # the model's own error, slowly varying
    nominal = {"r": {"speed_rad_s": truth - form_error}}
    # absorbs the form error on the strokes where it is positive, makes it 30 % worse elsewhere
    absorbing = {"r": {"speed_rad_s": truth - np.where(form_error > 0, 0.0, 1.3 * form_error)}}
    c = compare([run], nominal, absorbing)
    assert c.z > 50 and c.relative_gain > 0.1  # beats white noise by far
    assert c.units_improved == 8 and c.p_units > 0.05 and not c.significant(1)  # but not the discrepancy
    everywhere = compare([run], nominal, {"r": {"speed_rad_s": truth - 0.2 * form_error}})
    assert everywhere.units_improved == 16 and everywhere.significant(7)


def _balance(balance: str, y: np.ndarray, terms: dict[str, np.ndarray]) -> BalanceData:
    full = {t.name: terms.get(t.name, np.zeros_like(y)) for t in TERMS[balance]}
    return BalanceData("r", balance, y, full, 5.0)


def test_sparse_regression_finds_the_one_term_and_nothing_in_noise():
    rng = np.random.default_rng(3)
    omega = np.concatenate([np.linspace(0, 140, 400), 100 + 30 * np.sin(np.linspace(0, 20, 400))])
    current = omega * 0.036 + 0.1 * np.sin(np.linspace(0, 50, omega.size))
    terms = {"sign(omega)": np.tanh(omega), "1": np.ones_like(omega), "omega": omega, "omega*|omega|": omega ** 2,
             "omega^2": omega ** 2, "q_motor": 1.3e-6 * omega, "i": current, "domega/dt": np.gradient(omega)}
    noise = rng.normal(0, 0.005, omega.size)
    fit = sparse_fit("rotor", [_balance("rotor", 3e-5 * omega ** 2 + noise, terms)])
    assert [t.name for t in fit.selected] == ["omega*|omega|"]
    assert fit.selected[0].coefficient == pytest.approx(3e-5, rel=0.02)
    assert "omega^2" in fit.selected[0].aliases
    assert sparse_fit("rotor", [_balance("rotor", noise, terms)]).selected == ()


def test_rotor_regression_corrects_its_own_terms_instead_of_rebuilding_its_residual():
    """A rotor residual computed from noisy signals with the nominal k_T, C_v, J_t, of a rig
    with a windage drag, a 2 % k_T error and a 2 % torque-per-pressure error (C_v already
    holding part of the windage, as a calibration leaves it). Free coefficients rebuild the
    residual (i at -k_T, J_t at -J_t, q_motor at D_m eta_m / (2 pi k_lk)); bounded ones
    leave the windage to explain it."""
    rng = np.random.default_rng(5)
    s = np.linspace(0, 40, 1600)
    omega = 100 + 30 * np.sin(s) + 10 * np.sin(2.7 * s)
    current = 0.036 * omega * (1 + 0.5 * np.sin(0.37 * s)) + 0.3 * np.sin(1.9 * s)  # several loads
    domega = np.gradient(omega, s[1] - s[0])
    k_t, c_v, j_t, per_pa, per_rad, k_lk = 0.92, 0.025, 0.025, 1.3e-6, 1.3e-6, 5.8e-12
    torque = 1.02 * k_t * current + 0.02 * omega + 2.5e-5 * omega ** 2 + j_t * domega
    dp, omega_m, current_m, domega_m = [x + rng.normal(0, 0.01 * np.std(x), x.size)
                                        for x in (torque / (0.98 * per_pa), omega, current, domega)]
    residual = per_pa * dp - k_t * current_m - c_v * omega_m - j_t * domega_m
    terms = {"sign(omega)": np.tanh(omega_m), "1": np.ones_like(s), "omega": omega_m, "omega*|omega|": omega_m ** 2,
             "omega^2": omega_m ** 2, "q_motor": per_rad * omega_m + k_lk * dp, "i": current_m, "domega/dt": domega_m}
    data = BalanceData("r", "rotor", residual, {t.name: terms.get(t.name, np.zeros_like(s)) for t in TERMS["rotor"]},
                       float(np.std(per_pa * dp)), {"i": k_t, "omega": c_v, "domega/dt": j_t})
    coef = {t.name: t.coefficient for t in sparse_fit("rotor", [data]).selected}
    assert coef["omega*|omega|"] == pytest.approx(2.5e-5, rel=0.1)
    assert 0 < coef["i"] < 0.05 * k_t  # a correction of k_T, the right way
    assert all(abs(coef.get(n, 0.0)) <= 0.5 * v * (1 + 1e-9) for n, v in data.calibration_scale.items())


def test_every_mechanism_is_a_set_of_known_parameters_within_the_schema():
    params = load_parameters()
    assert {m.id for m in MECHANISMS} >= {"motor_back_pressure", "shaft_misalignment", "rectifier_drop",
                                          "entrained_air", "accumulator_precharge", "motor_leakage", "sensor_skew"}
    for m in MECHANISMS:
        assert m.origin and m.term and m.parameters
        for p in m.parameters:
            assert p.lower <= p.initial <= p.upper and p.scale > 0
            if not m.is_measurement:
                schema = params.parameters[p.name]
                assert params[p.name] in (0.0, p.initial) or p.name == "p_precharge_gauge_pa"
                assert schema.min is None or p.lower >= schema.min
                assert schema.max is None or p.upper <= schema.max
        for balance, terms in m.signatures.items():
            assert set(terms) <= {t.name for t in TERMS[balance]}
    assert "quadratic_drag_nm_s2_rad2" not in {p.name for m in MECHANISMS for p in m.parameters}
    assert {p.name for p in MECHANISM_BY_ID["sensor_skew"].parameters} == {skew_name(c) for c in COMPARED_CHANNELS}
    for c in CONFOUNDED:
        assert set(c.members) <= set(MECHANISM_BY_ID) and c.separating_measurement


def _square(x: int) -> int:
    return x * x


def _final_speed(job: tuple) -> float:
    params, experiment = job
    return float(simulate(params, experiment, sample_rate_hz=1000.0).channels["speed_rad_s"][-1])


def _reference_speeds() -> tuple[list, list[float]]:
    params = load_parameters()
    jobs = [(params, Experiment("sine", Sine(1.0, 0.025), load, 0.32, 1.0)) for load in (11.0, 40.0)]
    with executor_for(None, 1) as serial:
        return jobs, serial.map(_final_speed, jobs)


def test_local_executors_map_in_order():
    jobs, reference = _reference_speeds()
    with executor_for(None, 2) as local:
        assert _counted_squares(local) == [0, 1, 4, 9, 16]
        assert local.map(_final_speed, jobs) == reference
        assert local.map(_blas_threads, range(2)) == [1, 1]


def _blas_threads(_: object) -> int:
    from threadpoolctl import threadpool_info

    return max((pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"), default=1)


def test_the_serial_executor_runs_its_linear_algebra_on_one_thread_as_the_workers_do():
    """A fit's round-off depends on the BLAS threads its steps ran on, and with it the
    valley the fit ends in: the executor must not change the results."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=2, user_api="blas"), executor_for(None, 1) as serial:
        assert _blas_threads(None) == 2
        assert serial.map(_blas_threads, range(2)) == [1, 1]
        assert _blas_threads(None) == 2


@pytest.mark.slow
def test_a_dask_cluster_maps_in_order_as_the_local_executors_do():
    from distributed import LocalCluster

    jobs, reference = _reference_speeds()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with executor_for(cluster.scheduler_address) as dask:
            assert "2 workers" in dask.description
            assert _counted_squares(dask) == [0, 1, 4, 9, 16]
            assert dask.map(_final_speed, jobs) == reference


def _counted_squares(executor) -> list[int]:
    """Two maps through Counted: each map announced, every item counted once as it finishes,
    the total growing from the expected 3 to the 5 submitted; results in the items' order."""
    reports: list[tuple[int, int]] = []
    counted = Counted(executor, lambda done, total: reports.append((done, total)), expected=3)
    results = counted.map(_square, range(3)) + counted.map(_square, range(3, 5))
    assert reports == [(0, 3), (0, 3), (1, 3), (2, 3), (3, 3), (3, 5), (4, 5), (5, 5)]
    return results


def test_the_constant_rotor_torque_set_is_confounded_transitively():
    """The Coulomb torque and the tank pressure are declared with the back pressure only,
    each pair; a chain of what the sensors cannot tell apart is itself confounded."""
    linked = {m for c in confounded_with("shaft_misalignment") for m in c.members}
    assert linked == {"shaft_misalignment", "motor_back_pressure", "return_pressure"}
    assert {m for c in confounded_with("return_pressure") for m in c.members} == linked
    assert confounded_with("rectifier_drop") == ()


def _recorded(truth: ParameterSet, load_ohm: float) -> PreparedRun:
    experiment = Experiment("sine", Sine(1.0, 0.025), load_ohm, 0.16, 1.2)
    sol = simulate(truth, experiment, sample_rate_hz=1000.0)
    run = MeasuredRun(f"r{load_ohm:g}", "sine", sol.time_s, dict(sol.channels), 1000.0, load_ohm, 0.16, 1.0, 0.025)
    return prepare(run)


def test_a_fit_moves_a_value_off_its_bound_at_zero():
    """A refill preload the reference left at its bound 0 is fitted back to the rig's:
    each finite-difference step is 5 % of the scale (scipy's diff_step, relative to the
    value, stepped a preload at 0 by less than a pascal, inside the integrator's error)."""
    params = load_parameters()
    rig = params.with_values({"p_cv_refill_pa": 0.5e5, "return_gauge_pa": 0.6e5}, "rig")
    runs = tuple(_recorded(rig, load) for load in (11.0, 40.0))
    start = Extension((), {"p_cv_refill_pa": 0.0, "return_gauge_pa": 0.6e5})
    fitted = fit(FitTask((), params, runs, (), start, ("c_v_nm_s_rad", "p_cv_refill_pa")))
    assert fitted.extension.values["p_cv_refill_pa"] == pytest.approx(0.5e5, rel=0.1)


def test_a_fit_that_ends_on_its_bound_reports_it_with_what_the_data_want():
    """A rig whose closed valves leak more than the calibration's span allows: the fit
    ends on the upper bound and the data press beyond it (the leak drawn at random above
    the bound; the test's truth, not the fit's)."""
    from model.diagnosis.bounds import bound_hits, bounds_json

    params = load_parameters()
    leak = float(np.random.default_rng(21).uniform(3e-12, 6e-12))
    rig = params.with_values({"valve_leak_m3_s_pa": leak}, "rig")
    runs = (_recorded(rig, 11.0),)
    fitted = fit(FitTask((), params, runs, (), Extension(), ("valve_leak_m3_s_pa",)))
    hits = {h.name: h for h in bound_hits(fitted)}
    assert hits["valve_leak_m3_s_pa"].side == "upper" and hits["valve_leak_m3_s_pa"].presses
    row, = (r for r in bounds_json(fitted, params) if r["name"] == "valve_leak_m3_s_pa")
    assert row["data_want"] == "above the bound" and row["bound"] == 1e-12
    assert "leak more than the model allows" in row["description"]


def test_a_prior_holds_an_identified_value_within_its_interval_where_the_trajectory_would_move_it():
    """A rig with a rectifier drop the fit does not have (drawn at random): fitted on the
    trajectory alone, k_V absorbs the drop and leaves its identified interval; with
    identification's k_V and R_in as priors it stays within it. The prior is what an
    identification of this rig would give (its value within its interval of the rig's)."""
    rng = np.random.default_rng(2116)
    params = load_parameters()
    k_v, r_in = (float(params[n]) * (1.0 + rng.uniform(-0.02, 0.02)) for n in ("k_v", "r_in_ohm"))
    rig = params.with_values({"k_v": k_v, "r_in_ohm": r_in, "rectifier_drop_v": float(rng.uniform(1.0, 2.0))}, "rig")
    nominal = params.with_values({"k_v": k_v, "r_in_ohm": r_in}, "identified")
    runs = tuple(_recorded(rig, load) for load in (11.0, 40.0))
    sigma = {"k_v": 0.002 * k_v, "r_in_ohm": 0.005 * r_in}
    priors = {n: (float(nominal[n]) + sigma[n] * float(rng.normal(0.0, 0.5)), sigma[n]) for n in sigma}
    alone = fit(FitTask((), nominal, runs, (), Extension(), ("k_v", "r_in_ohm")))
    held = fit(FitTask((), nominal, runs, (), Extension(), ("k_v", "r_in_ohm"), priors=priors))
    mean, std = priors["k_v"]
    assert abs(alone.extension.values["k_v"] - mean) > 3 * std
    assert abs(held.extension.values["k_v"] - mean) < 1.96 * std


def test_a_starts_linear_floor_is_the_bounded_least_squares_of_its_slopes_full_or_reduced():
    """The screen's floor (reduced.linear_floor) is the same from all the rows and from
    their n + 1 numbers in the basis of [f J], with a bound active; it lies above the
    unbounded floor."""
    from model.diagnosis.reduced import Reduced, linear_floor

    rng = np.random.default_rng(20)
    jac = rng.normal(size=(5000, 4)) * np.array([1.0, 0.3, 2.0, 1e-3])
    u = np.array([0.5, 1.0, 0.2, 0.0])
    f = jac @ np.array([0.4, -2.0, 0.1, 3.0]) + 0.01 * rng.normal(size=5000)
    lower, upper = np.array([-1.0, -1.0, -1.0, -1.0]), np.array([1.0, 2.0, 1.0, 1.0])

    def write_transposed(_u: np.ndarray, out: np.ndarray) -> None:
        out[:] = jac.T

    reduced = Reduced(lambda _u: f, write_transposed, 4)
    full = linear_floor(f, jac, u, lower, upper)
    assert linear_floor(reduced.residuals(u), reduced.jacobian(u), u, lower, upper) == pytest.approx(full, rel=1e-9)
    unbounded = np.linalg.lstsq(jac, -f, rcond=None)[0]
    assert full > 1.5 * float(np.sum((f + jac @ unbounded) ** 2))  # the bound holds the third value


def test_the_reduced_residuals_take_the_full_problems_path():
    """least_squares on the n + 1 reduced residuals (model/diagnosis/reduced.py) follows the
    full problem's path: a bounded, nonlinear fit of 3000 rows ends at the same point after
    the same evaluations, and the full residuals and Jacobian come back at the end."""
    from scipy.optimize import least_squares

    from model.diagnosis.reduced import Reduced

    t = np.linspace(0.0, 4.0, 3000)
    rng = np.random.default_rng(21)
    data = 1.5 * np.exp(-0.7 * t) * np.sin(3.0 * t + 0.4) + 0.02 * rng.normal(size=t.size)

    def residuals(u: np.ndarray) -> np.ndarray:
        return u[0] * np.exp(-u[1] * t) * np.sin(u[2] * t + u[3]) - data

    def transposed_jacobian(u: np.ndarray, out: np.ndarray) -> None:
        e, s, c = np.exp(-u[1] * t), np.sin(u[2] * t + u[3]), np.cos(u[2] * t + u[3])
        out[0], out[1], out[2], out[3] = e * s, -u[0] * t * e * s, u[0] * t * e * c, u[0] * e * c

    def jacobian(u: np.ndarray) -> np.ndarray:
        out = np.empty((4, t.size))
        transposed_jacobian(u, out)
        return out.T

    bounds = (np.array([0.0, 0.0, 2.0, -1.0]), np.array([1.2, 2.0, 4.0, 1.0]))  # the amplitude held below 1.5
    u0 = np.array([1.0, 0.2, 2.5, 0.0])
    whole = least_squares(residuals, u0, jac=jacobian, bounds=bounds, method="trf", xtol=1e-10, ftol=1e-10)
    reduced = Reduced(residuals, transposed_jacobian, 4)
    small = least_squares(reduced.residuals, u0, jac=reduced.jacobian, bounds=bounds, method="trf",
                          xtol=1e-10, ftol=1e-10)
    assert whole.x[0] == pytest.approx(1.2, abs=1e-6)  # on its bound: the bounds' path is tested too
    assert small.nfev == whole.nfev and small.njev == whole.njev
    np.testing.assert_allclose(small.x, whole.x, rtol=1e-9, atol=1e-12)
    assert small.cost == pytest.approx(whole.cost, rel=1e-12)
    f, jac = reduced.full(small.x)
    np.testing.assert_allclose(f, residuals(small.x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(jac, jacobian(small.x), rtol=0, atol=1e-15)
