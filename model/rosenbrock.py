"""The model's integrator: an adaptive, L-stable, second-order Rosenbrock method (ROS2)
with the system's analytic Jacobian, compiled with numba.

Why this method: the oil's bulk modulus makes the volumes stiff (time constants of
microseconds in the laminar region of the orifices, against a 1 s excitation). An
L-stable linearly-implicit method needs no Newton iterations: one 6x6 LU factorisation
and two solves per step. The exact Jacobian keeps its order; the embedded first-order
solution gives the error estimate, so the step grows to milliseconds on the smooth parts
of a cycle and shrinks at valve openings. Output at the requested sample rate comes from
cubic Hermite interpolation between steps; the derived channels (model/derived.py) are
computed from the stored states afterwards, in one compiled loop over the block.

ROS2 (Verwer, Spee, Blom, Hundsdorfer, SIAM J. Sci. Comput. 20, 1999), gamma = 1 + 1/sqrt 2,
applied to the autonomous system with time as an extra state (so df/dt enters exactly):

    (I - gamma h J) k1 = f(t, y) + gamma h f_t
    (I - gamma h J) k2 = f(t + h, y + h k1) - 2 k1 - gamma h f_t
    y_new = y + 3/2 h k1 + 1/2 h k2,       error = 1/2 h (k1 + k2)
"""

from __future__ import annotations

import math

import numpy as np

from model.compiled import jit, jit_inline
from model.system import N_STATES, evaluate

_evaluate_inlined = jit_inline(getattr(evaluate, "py_func", evaluate))
"""model.system.evaluate, inlined by numba into the step loop (its body part of the
loop's: the ~50 constants and the arrays not handed over as arguments twice a step;
about 6 % of the integration, the same results bit for bit). Its Python function, or
evaluate itself where numba's decorator is the identity (bench/simulate.py's plain-Python
reference)."""

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)

STAT_NFEV, STAT_NJEV, STAT_STEPS, STAT_REJECTED = range(4)
N_STATS = 4


@jit
def _lu_factor(m, piv) -> None:
    """LU with partial pivoting of the N_STATES x N_STATES m, in place. The size is the
    compile-time constant, not m.shape[0], so that the compiler unrolls the short loops."""
    n = N_STATES
    for k in range(n):
        p = k
        big = abs(m[k, k])
        for i in range(k + 1, n):
            if abs(m[i, k]) > big:
                big = abs(m[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = m[k, j]
                m[k, j] = m[p, j]
                m[p, j] = tmp
        inv = 1.0 / m[k, k]
        for i in range(k + 1, n):
            if m[i, k] != 0.0:  # the Jacobian is sparse: a zero's row update would change nothing
                m[i, k] *= inv
                for j in range(k + 1, n):
                    m[i, j] -= m[i, k] * m[k, j]


@jit
def _lu_solve(m, piv, b) -> None:
    """Solve with _lu_factor's m and piv, b in place; a zero of m skipped (the same
    result: subtracting 0 * b[j] changes nothing)."""
    n = N_STATES
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        for j in range(i):
            if m[i, j] != 0.0:
                b[i] -= m[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            if m[i, j] != 0.0:
                b[i] -= m[i, j] * b[j]
        b[i] /= m[i, i]


@jit
def _input(t, t0, dt, xs, vs, accs):
    """Excitation at time t, linear between the input samples."""
    u = (t - t0) / dt
    k = min(max(int(math.floor(u)), 0), len(xs) - 2)
    w = u - k
    return (xs[k] + w * (xs[k + 1] - xs[k]), vs[k] + w * (vs[k + 1] - vs[k]),
            accs[k] + w * (accs[k + 1] - accs[k]))


@jit
def integrate(y, t0, dt, xs, vs, accs, c, rtol, h, h_max, nominals, out, stats):
    """Advance y in place from t0 over len(xs)-1 sample intervals of dt.

    xs, vs, accs hold the excitation at t0 + k dt, k = 0..n; out, (N_STATES, n + 1) and
    channel-major, receives the state at t0 + k dt in out[:, k], k = 1..n (column 0 is
    the caller's). Returns the step size to continue with. stats counts right-hand-side
    and Jacobian evaluations, steps and rejected steps.
    """
    n_out = len(xs) - 1
    if out.shape[0] != N_STATES or out.shape[1] != n_out + 1:
        raise ValueError("integrate: out must be (N_STATES, len(xs)), channel-major")
    t_end = t0 + n_out * dt
    f = np.empty(N_STATES)
    ft = np.empty(N_STATES)
    jac = np.empty((N_STATES, N_STATES))
    f_new = np.empty(N_STATES)
    ft_new = np.empty(N_STATES)
    jac_new = np.empty((N_STATES, N_STATES))
    f1 = np.empty(N_STATES)
    m = np.empty((N_STATES, N_STATES))
    piv = np.empty(N_STATES, dtype=np.int64)
    weights = np.empty((4, 0))
    k1 = np.empty(N_STATES)
    k2 = np.empty(N_STATES)
    y1 = np.empty(N_STATES)
    y_new = np.empty(N_STATES)

    t = t0
    x, v, a = _input(t, t0, dt, xs, vs, accs)
    evaluate(y, x, v, a, c, f, jac, ft)
    stats[0] += 1
    stats[1] += 1
    next_out = 0
    while next_out < n_out:
        h = min(h, h_max, t_end - t)
        if t_end - t - h < 1e-12 * dt:
            h = t_end - t
        for i in range(N_STATES):
            for j in range(N_STATES):
                m[i, j] = -GAMMA * h * jac[i, j]
            m[i, i] += 1.0
        _lu_factor(m, piv)
        for i in range(N_STATES):
            k1[i] = f[i] + GAMMA * h * ft[i]
        _lu_solve(m, piv, k1)
        for i in range(N_STATES):
            y1[i] = y[i] + h * k1[i]
        x, v, a = _input(t + h, t0, dt, xs, vs, accs)
        _evaluate_inlined(y1, x, v, a, c, f1, None, None)  # the stage needs the rates alone
        stats[0] += 1
        for i in range(N_STATES):
            k2[i] = f1[i] - 2.0 * k1[i] - GAMMA * h * ft[i]
        _lu_solve(m, piv, k2)
        err = 0.0
        for i in range(N_STATES):
            y_new[i] = y[i] + 1.5 * h * k1[i] + 0.5 * h * k2[i]
            e = 0.5 * h * (k1[i] + k2[i]) / (rtol * nominals[i])
            err += e * e
        err = math.sqrt(err / N_STATES)
        if err <= 1.0 or h <= 1e-12:
            _evaluate_inlined(y_new, x, v, a, c, f_new, jac_new, ft_new)
            stats[0] += 1
            stats[1] += 1
            stats[2] += 1
            t_step_end = t + h
            first = next_out
            while next_out < n_out and t0 + (next_out + 1) * dt <= t_step_end + 1e-9 * dt:
                next_out += 1
            if next_out - first > weights.shape[1]:
                weights = np.empty((4, next_out - first))
            _dense_output(y, f, y_new, f_new, t, h, t0, dt, first, next_out - first, weights, out)
            t = t_step_end
            y[:] = y_new
            f, f_new = f_new, f  # the accepted step's evaluation becomes the present one
            ft, ft_new = ft_new, ft
            jac, jac_new = jac_new, jac
        else:
            stats[3] += 1
        h = h * min(5.0, max(0.2, 0.9 / math.sqrt(max(err, 1e-10))))
    return h


@jit
def _dense_output(y0, f0, y1, f1, t, h, t0, dt, first, count, weights, out) -> None:
    """Cubic Hermite interpolation of the step [t, t+h] at the output times t0 + k dt,
    k = first+1 .. first+count, into out[:, k]: the four weights of each sample first
    (into weights, at least count wide), then each state's samples, contiguous in the
    channel-major out, in one loop the compiler vectorises. The squares as products,
    not ** 2 (a libm pow call per sample)."""
    for j in range(count):
        s = (t0 + (first + j + 1) * dt - t) / h
        r = 1.0 - s
        weights[0, j] = (1.0 + 2.0 * s) * (r * r)
        weights[1, j] = s * (r * r) * h
        weights[2, j] = s * s * (3.0 - 2.0 * s)
        weights[3, j] = s * s * (s - 1.0) * h
    for i in range(N_STATES):
        at0, slope0, at1, slope1 = y0[i], f0[i], y1[i], f1[i]
        for j in range(count):
            out[i, first + 1 + j] = (weights[0, j] * at0 + weights[1, j] * slope0 + weights[2, j] * at1
                                     + weights[3, j] * slope1)
