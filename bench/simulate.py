"""Benchmark: `regen simulate`'s work against a compiled Rosenbrock peer, in one process.

Simulates 10 s of 1 Hz / 25 mm / 20 ohm / 0.32 L with 10 kHz output, and times, best of
several taken in turns (round by round, so that the shared machine's load falls on all
alike), each of:

- ours: `simulate()` and `Solution.summary()`, all that `regen simulate` computes
  (sampling the excitation, the states at 10 kHz, every derived channel from them by
  derive_block into a fresh (39, n) buffer, 31 MB, the summary's sums over its window
  taken in the same pass, chunk by chunk while the chunk's channels are in the cache
  (model/window_sums.py); then the summary and the energy audit from those sums);
- ours, integration alone: the same integrator asked for the states only;
- the peer: a compiled Rosenbrock integrator written the way a peer project would write
  one, on the same compiled model (the same right-hand side, analytic Jacobian, ROS2
  tableau, tolerance and Hermite output, so both take the same steps): it samples the
  excitation (as ours does, inside the timing: both sides pay it), solves each stage
  with `numpy.linalg.solve` (LAPACK, factorising per solve), stores the states at 10 kHz
  row by row, and computes the derived channels from them in a second compiled pass (the
  states transposed to one row per state, a copy it pays, then derive_block, as ours,
  without the sums), then the summary in a third pass, from the stored channels;
- the peer, integration alone;
- the excitation's sampling alone;
- the parts of the work after the integration: the peer's channel pass alone (stored
  states to a fresh (39, n) buffer), the peer's summary alone (from the stored channels
  of one of our runs) and ours alone (from the sums taken with its channels);
- the reference: the same model as plain Python (numba's decorator replaced by the
  identity) integrated by scipy.integrate.solve_ivp (Radau, rtol 1e-8, analytic
  Jacobian), for the accuracy of the mean regenerated power over the last 5 s.

What the peer shares with ours, exactly: the excitation's sampling (Sine.sample), the
model's compiled right-hand side and Jacobian (model.system.evaluate, the same code:
ours has numba inline it into its step loop, the peer calls it; at the second stage the
rates alone, as ours asks for them, since the stage needs no Jacobian), the
excitation's linear interpolation (model.rosenbrock._input), the Hermite output's
formula (its weights and order of operations, so that both give the same states bit for
bit), the channel code (model.derived_kernel.derive_block: the
pressures by one vectorised exp, each quantity in a vectorised loop over chunks of
samples; the same channels as derive, the per-sample pass, tests/test_model_channels.py), and Solution.summary's formulas (the means, efficiencies
and peaks from the window's integrals and extremes, the energy balance from the works
and stored energies). Its own are the integrator loop (LAPACK solves, numpy temporaries
per step), the dense output sample by sample into row-major stored states (ours: a
step's samples at once, state by state into channel-major states,
model.rosenbrock._dense_output), their transposed copy, the second pass, and the
summary's integrals, extremes and chamber energy taken in a third pass over the stored
channels (Solution.summary without window sums: energy.integrals, numpy's max and min,
energy.audit; the same summary to round-off, tests/test_model_channels.py), as a project
that computes its channels and then summarises them does. Ours takes them in the
channel pass instead, which the peer's channel pass (derive_block without sums) skips.

Prints the throughput of each (simulated seconds per wall second) and the ratios:
ours / peer (issue 14's target: >= 2), ours / our integration alone (what the channels
and the summary cost), the peer's integration / ours (issue 14 measured a compiled
Rosenbrock peer at 176x real time against 400x for our integration alone: 0.44), ours /
reference, and the power's difference from the reference (target within 0.1 %). Then
where the time after the integration goes: the excitation and the channel pass are the
same code on both sides; the peer then summarises from the stored channels, ours from
its sums (each part timed alone, in turns with the rest, so with colder caches than
inside a run: a little above what a run spends); "ratio's ceiling" is the ratio were
ours' sums in the channel pass free, (peer's integration + that shared work + the peer's
summary) / (our integration + that shared work + our summary from the sums), and the
line "ratio 2 needs" gives the most ours may spend after its integration for a ratio of
2, to set beside that work.

Run: .venv/bin/python bench/simulate.py
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import time
from collections.abc import Callable

import numba
import numpy as np
from scipy.integrate import solve_ivp

from model import Experiment, Sine, load_parameters, simulate
from model.compiled import jit
from model.derived import DERIVED_NAMES
from model.derived_kernel import N_CHANNELS, derive, derive_block
from model.rosenbrock import GAMMA, N_STATS, _input, integrate
from model.simulator import DEFAULT_MAX_STEP_S, DEFAULT_RTOL
from model.solution import Solution
from model.system import N_STATES, STATE_NOMINALS, build_constants, evaluate, initial_state

DURATION_S = 10.0
FS_HZ = 10_000.0
EXCITATION = Sine(1.0, 0.025)
REPEATS = 9


@jit
def peer_integrate(y, dt, xs, vs, accs, c, rtol, h, h_max, nominals, out_y, stats):
    """ROS2 as a peer writes it: the stages solved by numpy.linalg.solve; states only."""
    n_out = len(xs) - 1
    t_end = n_out * dt
    f = np.empty(N_STATES)
    ft = np.empty(N_STATES)
    jac = np.empty((N_STATES, N_STATES))
    f1 = np.empty(N_STATES)
    f_new = np.empty(N_STATES)
    ft_new = np.empty(N_STATES)
    jac_new = np.empty((N_STATES, N_STATES))
    t = 0.0
    x, v, a = _input(t, 0.0, dt, 0, xs, vs, accs)
    evaluate(y, x, v, a, c, f, jac, ft)
    stats[0] += 1
    next_out = 0
    while next_out < n_out:
        h = min(h, h_max, t_end - t)
        if t_end - t - h < 1e-12 * dt:
            h = t_end - t
        m = np.eye(N_STATES) - GAMMA * h * jac
        k1 = np.linalg.solve(m, f + GAMMA * h * ft)
        x, v, a = _input(t + h, 0.0, dt, 0, xs, vs, accs)
        evaluate(y + h * k1, x, v, a, c, f1, None, None)
        stats[0] += 1
        k2 = np.linalg.solve(m, f1 - 2.0 * k1 - GAMMA * h * ft)
        y_new = y + 1.5 * h * k1 + 0.5 * h * k2
        err = math.sqrt(np.mean((0.5 * h * (k1 + k2) / (rtol * nominals)) ** 2))
        if err <= 1.0 or h <= 1e-12:
            evaluate(y_new, x, v, a, c, f_new, jac_new, ft_new)
            stats[0] += 1
            stats[2] += 1
            while next_out < n_out and (next_out + 1) * dt <= t + h + 1e-9 * dt:
                peer_hermite(y, f, y_new, f_new, t, h, (next_out + 1) * dt, out_y, next_out)
                next_out += 1
            t += h
            y[:] = y_new
            f[:] = f_new
            ft[:] = ft_new
            jac[:, :] = jac_new
        else:
            stats[3] += 1
        h = h * min(5.0, max(0.2, 0.9 / math.sqrt(max(err, 1e-10))))
    return h


@jit
def peer_hermite(y0, f0, y1, f1, t, h, t_out, out, row) -> None:
    """The peer's dense output, sample by sample into its row-major states: the cubic
    Hermite interpolation of the step [t, t+h] at t_out into out[row], the same formula,
    weights and order of operations as ours (model.rosenbrock._dense_output)."""
    s = (t_out - t) / h
    r = 1.0 - s
    h00 = (1.0 + 2.0 * s) * (r * r)
    h10 = s * (r * r) * h
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0) * h
    for i in range(N_STATES):
        out[row, i] = h00 * y0[i] + h10 * f0[i] + h01 * y1[i] + h11 * f1[i]


def best_of_interleaved(runs: dict[str, Callable[[], object]]) -> dict[str, tuple[float, object]]:
    """The shortest of REPEATS wall times of each run(), after one untimed call each
    (compilation). The runs take turns, round by round, so that a change in the shared
    machine's load falls on all of them alike and their ratios stay comparable."""
    results = {name: run() for name, run in runs.items()}
    fastest = dict.fromkeys(runs, math.inf)
    for _ in range(REPEATS):
        for name, run in runs.items():
            t0 = time.perf_counter()
            results[name] = run()
            fastest[name] = min(fastest[name], time.perf_counter() - t0)
    return {name: (fastest[name], results[name]) for name in runs}


def ours(params) -> dict:
    exp = Experiment("sine", EXCITATION, 20.0, 0.32, DURATION_S)

    def run():
        sol = simulate(params, exp, FS_HZ)
        return sol, sol.summary()

    return run


def _samples(params):
    n = int(round(DURATION_S * FS_HZ))
    t = np.arange(n + 1) / FS_HZ
    x, v, a = EXCITATION.sample(t)
    return t, x, v, a, build_constants(params, 0.32, 20.0)


def ours_states_only(params):
    t, x, v, a, c = _samples(params)

    def run():
        y = initial_state(c)
        states = np.empty((N_STATES, t.size))
        states[:, 0] = y
        stats = np.zeros(N_STATS, dtype=np.int64)
        integrate(y, 0.0, 1.0 / FS_HZ, x, v, a, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S, STATE_NOMINALS,
                  states, stats)
        return stats

    return run


def peer(params):
    """The peer's whole job: the excitation's samples, states, then channels, then the
    same summary as ours."""
    t, _, _, _, c = _samples(params)
    exp = Experiment("sine", EXCITATION, 20.0, 0.32, DURATION_S)

    def run():
        x, v, a = EXCITATION.sample(t)
        y = initial_state(c)
        states = np.empty((t.size, N_STATES))
        states[0] = y
        stats = np.zeros(N_STATS, dtype=np.int64)
        peer_integrate(y, 1.0 / FS_HZ, x, v, a, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S, STATE_NOMINALS,
                       states[1:], stats)
        derived = np.empty((N_CHANNELS, t.size))
        derive_block(np.ascontiguousarray(states.T), x, v, c, derived)  # the peer's second compiled pass
        sol = Solution(time_s=t, channels={**dict(zip(DERIVED_NAMES, derived)), "displacement_m": x,
                                           "velocity_m_s": v},
                       conditions={}, constants=c, j_t=params["j_t_kg_m2"], l_in=params["l_in_h"],
                       period_s=exp.period_s)
        return sol, sol.summary(), stats

    return run


def channel_pass(params):
    """The peer's second pass alone: every channel from stored states into fresh memory."""
    t, x, v, a, c = _samples(params)
    states = np.empty((t.size, N_STATES))
    states[0] = initial_state(c)
    peer_integrate(initial_state(c), 1.0 / FS_HZ, x, v, a, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S, STATE_NOMINALS,
                   states[1:], np.zeros(N_STATS, dtype=np.int64))

    def run():
        derived = np.empty((N_CHANNELS, t.size))
        derive_block(np.ascontiguousarray(states.T), x, v, c, derived)
        return derived

    return run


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


def reference(params) -> tuple[float, float]:
    """solve_ivp (Radau, rtol 1e-8) on the plain-Python model: wall time, mean power."""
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
    out = np.empty((N_CHANNELS, len(t_eval)))
    derive(ys, x, v, c, out)
    m = t_eval >= DURATION_S - 5.0
    return elapsed, float(np.mean(out[DERIVED_NAMES.index("power_reg_w"), m]))


def _power(sol) -> float:
    m = sol.time_s >= DURATION_S - 5.0
    return float(np.mean(sol.channels["power_reg_w"][m]))


def main() -> None:
    params = load_parameters()
    c = build_constants(params, 0.32, 20.0)
    x, v, a = _samples(params)[1:4]
    t = _samples(params)[0]
    ours_sol = simulate(params, Experiment("sine", EXCITATION, 20.0, 0.32, DURATION_S), FS_HZ)
    timed = best_of_interleaved({
        "ours": ours(params),
        "states": ours_states_only(params),
        "peer": peer(params),
        "peer_states": lambda: peer_integrate(
            initial_state(c), 1.0 / FS_HZ, x, v, a, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S, STATE_NOMINALS,
            np.empty((int(DURATION_S * FS_HZ), N_STATES)), np.zeros(N_STATS, dtype=np.int64)),
        "excitation": lambda: EXCITATION.sample(t),
        "channels": channel_pass(params),
        "summary": dataclasses.replace(ours_sol, window_sums=None).summary,  # the peer's: from the stored channels
        "summary_sums": ours_sol.summary,  # ours: from the sums taken with the channels
    })
    t_ours, (sol, _) = timed["ours"]
    t_states, _ = timed["states"]
    t_peer, (peer_sol, _, peer_stats) = timed["peer"]
    t_peer_states, _ = timed["peer_states"]
    t_excitation, _ = timed["excitation"]
    t_channels, _ = timed["channels"]
    t_summary, _ = timed["summary"]
    t_summary_sums, _ = timed["summary_sums"]
    t_ref, p_ref = reference(params)
    rt = lambda seconds: DURATION_S / seconds  # noqa: E731
    print(f"{DURATION_S:g} s simulated at 1 Hz / 25 mm / 20 ohm / 0.32 L, 10 kHz output, best of {REPEATS}, in turns:")
    print(f"  ours (simulate + summary, {len(DERIVED_NAMES)} channels): {t_ours * 1e3:7.1f} ms  {rt(t_ours):6.0f} x real time"
          f"   ({sol.stats['rhs_evaluations']} RHS, {sol.stats['jacobian_evaluations']} Jacobian evaluations,"
          f" {sol.stats['steps']} steps)")
    print(f"  ours, integration alone:              {t_states * 1e3:7.1f} ms  {rt(t_states):6.0f} x real time")
    print(f"  peer (compiled ROS2, LAPACK solves, channels after, summary after): {t_peer * 1e3:7.1f} ms"
          f"  {rt(t_peer):6.0f} x real time   ({peer_stats[2]} steps)")
    print(f"  peer, integration alone:              {t_peer_states * 1e3:7.1f} ms  {rt(t_peer_states):6.0f} x real time")
    print(f"  reference (solve_ivp Radau rtol 1e-8, pure Python, states only): {t_ref:.2f} s")
    print(f"ratio ours / peer:                      {t_peer / t_ours:5.2f}   (target >= 2)")
    print(f"ratio ours / our integration alone:     {t_states / t_ours:5.2f}   (1 = channels and summary free)")
    print(f"ratio peer / our integration alone:     {t_states / t_peer_states:5.2f}   (issue 14's peer: 176/400 = 0.44)")
    print(f"ratio ours / reference:                 {t_ref / t_ours:5.0f}")
    after_ours, after_peer = t_ours - t_states, t_peer - t_peer_states
    shared = t_excitation + t_channels
    print(f"after the integration: ours {after_ours * 1e3:.1f} ms, peer {after_peer * 1e3:.1f} ms; of it the same code on"
          f" both sides: the excitation {t_excitation * 1e3:.1f} ms, the channel pass {t_channels * 1e3:.1f} ms"
          f" (the peer's, into fresh memory): {shared * 1e3:.1f} ms; then the summary from the stored channels"
          f" (the peer's) {t_summary * 1e3:.1f} ms, from the sums taken with them (ours) {t_summary_sums * 1e3:.1f} ms")
    print(f"ratio's ceiling, ours' sums in the channel pass free: "
          f"{(t_peer_states + shared + t_summary) / (t_states + shared + t_summary_sums):5.2f}")
    print(f"ratio 2 needs ours after the integration <= peer / 2 - our integration = {(t_peer / 2 - t_states) * 1e3:.1f} ms")
    p_ours, p_peer = _power(sol), _power(peer_sol)
    print(f"mean regenerated power: ours {p_ours:.3f} W, peer {p_peer:.3f} W, reference {p_ref:.3f} W,"
          f" ours - reference {100 * (p_ours - p_ref) / p_ref:+.4f} %   (target within 0.1 %)")


if __name__ == "__main__":
    main()
