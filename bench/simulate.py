"""Benchmark: the model's integrator against a plain scipy reference, in one process.

Simulates 10 s of 1 Hz / 25 mm / 20 ohm / 0.32 L with 10 kHz output and prints
- simulated seconds per wall second (integration plus every derived channel);
- the same model (the same component functions, executed as plain Python: numba's
  decorator replaced by the identity) integrated by scipy.integrate.solve_ivp (Radau,
  rtol 1e-8, analytic Jacobian) as the reference, with the ratio of the two times and the
  relative difference in mean regenerated power over the last 5 s.

Targets (issue 2): >= 30x faster than the reference, mean power within 0.1 % of it,
>= 250x faster than real time on one core.

Run: .venv/bin/python bench/simulate.py
"""

from __future__ import annotations

import contextlib
import sys
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

from model import Experiment, Sine, load_parameters, simulate
from model.system import (
    DERIVED_NAMES,
    STATE_NOMINALS,
    build_constants,
    derive_all,
    initial_state,
)

DURATION_S = 10.0
FS_HZ = 10_000.0
EXCITATION = Sine(1.0, 0.025)


@contextlib.contextmanager
def _pure_python_model():
    """Import model.system afresh with numba.njit as the identity: plain Python."""
    saved = {k: v for k, v in sys.modules.items() if k == "model" or k.startswith("model.")}
    for k in saved:
        del sys.modules[k]
    real = numba.njit
    numba.njit = lambda *a, **kw: a[0] if a and callable(a[0]) else (lambda f: f)
    try:
        import model.system as pure_system

        yield pure_system
    finally:
        numba.njit = real
        for k in [k for k in sys.modules if k == "model" or k.startswith("model.")]:
            del sys.modules[k]
        sys.modules.update(saved)


def ours(params) -> tuple[float, float, float, dict]:
    """Best of 5: the integration with every state at 10 kHz, and the same plus all 39
    derived channels (pressures, flows, powers, losses) at 10 kHz."""
    exp = Experiment("sine", EXCITATION, 20.0, 0.32, DURATION_S)
    simulate(params, Experiment("sine", EXCITATION, 20.0, 0.32, 0.1)).channels  # compile / load cache
    states_only, with_channels = np.inf, np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        sol = simulate(params, exp, FS_HZ)
        t1 = time.perf_counter()
        power = sol.channels["power_reg_w"]
        t2 = time.perf_counter()
        states_only, with_channels = min(states_only, t1 - t0), min(with_channels, t2 - t0)
    m = sol.time_s >= DURATION_S - 5.0
    return states_only, with_channels, float(np.mean(power[m])), sol.stats


def reference(params) -> tuple[float, float, int]:
    c = build_constants(params, 0.32, 20.0)
    with _pure_python_model() as pure:
        n = pure.N_STATES
        f, jac, ft = np.empty(n), np.empty((n, n)), np.empty(n)

        def excitation(t):
            x, v, a = EXCITATION.sample(np.array([t]))
            return x[0], v[0], a[0]

        def fun(t, y):
            x, v, a = excitation(t)
            pure.evaluate(y, x, v, a, c, f, jac, ft)
            return f.copy()

        def jacobian(t, y):
            x, v, a = excitation(t)
            pure.evaluate(y, x, v, a, c, f, jac, ft)
            return jac.copy()

        t_eval = np.arange(int(DURATION_S * FS_HZ) + 1) / FS_HZ
        t0 = time.perf_counter()
        res = solve_ivp(fun, (0.0, DURATION_S), initial_state(c), method="Radau", t_eval=t_eval,
                        rtol=1e-8, atol=1e-8 * STATE_NOMINALS, jac=jacobian)
        elapsed = time.perf_counter() - t0
    ys = np.ascontiguousarray(res.y.T)
    x, v, _ = EXCITATION.sample(t_eval)
    out = np.empty((len(DERIVED_NAMES), len(t_eval)))
    derive_all(ys, x, v, c, out)
    m = t_eval >= DURATION_S - 5.0
    return elapsed, float(np.mean(out[DERIVED_NAMES.index("power_reg_w"), m])), res.nfev


def main() -> None:
    params = load_parameters()
    t_states, t_all, p_ours, stats = ours(params)
    t_ref, p_ref, nfev_ref = reference(params)
    print(f"model (ROS2, numba, analytic Jacobian), {DURATION_S:g} s simulated, 10 kHz output:")
    print(f"  states only:            {t_states * 1e3:7.1f} ms  -> {DURATION_S / t_states:5.0f} x real time"
          f"   ({stats['rhs_evaluations']} RHS, {stats['jacobian_evaluations']} Jacobian evaluations, {stats['steps']} steps)")
    print(f"  with all 39 channels:   {t_all * 1e3:7.1f} ms  -> {DURATION_S / t_all:5.0f} x real time")
    print(f"reference (solve_ivp Radau rtol 1e-8, pure Python RHS, states only): {t_ref:.2f} s ({nfev_ref} RHS evaluations)")
    print(f"speed-up over the reference: {t_ref / t_states:.0f} x (states), {t_ref / t_all:.0f} x (with channels)"
          f"   (target >= 30 x)")
    print(f"mean regenerated power: model {p_ours:.3f} W, reference {p_ref:.3f} W, "
          f"difference {100 * (p_ours - p_ref) / p_ref:+.4f} %   (target within 0.1 %)")
    print("real-time target: >= 250 x on one core")


if __name__ == "__main__":
    main()
