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

Forward sensitivities S = dy/dp (integrate's dc_dp, s, s_out; model/sensitivity.py) follow
the steps the states take, by the same method applied to S' = J(y(t)) S + f_p(y(t)), each
stage with the matrix of its own point:

    (I - gamma h J(y)) K1 = J(y) S + f_p(y)
    (I - gamma h J(y')) K2 = J(y') (S + h K1) + f_p(y') - 2 K1,      y' = y_new
    S_new = S + 3/2 h K1 + 1/2 h K2

The states' second stage is at y1 = y + h k1, time t + h; the sensitivities' is at the
accepted end point y_new, the same time, whose J and f_p the step evaluates anyway (they
are the next step's). y_new - y1 = h (k1 + k2) / 2 is the step's error estimate, held
below the tolerance, so J(y_new) stands for J(y1) to within the error the states are
allowed, and a stage evaluation per step is saved (the sensitivity integrations of
bench/diagnose.py's 22 runs with 12 parameters took 1.2x less CPU than with the stage at
y1, the two compared in one process; their errors against central differences, the same).
For a constant J this is ROS2 itself; J(y') - J(y) = O(h) keeps the local error O(h^3)
(ROS2 is of order two with any matrix in place of the Jacobian: Verwer et al. 1999), and
the stage's own matrix keeps the stage stable where J changes by orders of magnitude
within a step (a valve opening, a chamber refilling near vacuum): with the step's matrix
there, h J(y') S grew without bound on such steps, which the states' error control does
not see. f_p = (df/dc) (dc/dp):
evaluate()'s slopes of the rates in the constants of SENSITIVE (model/system.py) times
dc_dp, the constants' slopes in the parameters. The error control looks at the states
alone, so the states are those of a run without sensitivities, bit for bit; S at the
output times is the cubic Hermite interpolant with the slopes J S + f_p. Measured against
central differences of whole simulations at a tolerance of 1e-9 (tests/test_sensitivity.py),
S converges with the tolerance: relative errors of 3e-3 at the fits' 1e-5, 4e-6 at 1e-9.
"""

from __future__ import annotations

import math

import numpy as np

from model.compiled import jit, jit_inline
from model.system import N_SENSITIVE, N_STATES, evaluate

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
def _input(t, origin, dt, first, xs, vs, accs):
    """Excitation at time t, linear between the input samples: xs[k] is the run's sample
    first + k, at origin + (first + k) dt (the sample's index and weight taken in the
    run's own numbers, so that a block of the run interpolates as the whole run does)."""
    u = (t - origin) / dt
    k = min(max(int(math.floor(u)), first), first + len(xs) - 2)
    w = u - k
    k -= first
    return (xs[k] + w * (xs[k + 1] - xs[k]), vs[k] + w * (vs[k + 1] - vs[k]),
            accs[k] + w * (accs[k + 1] - accs[k]))


@jit
def _beyond(t, origin, dt, first, n_inputs) -> bool:
    """Whether _input at t would need a sample after the last of the n_inputs given."""
    return int(math.floor((t - origin) / dt)) + 1 > first + n_inputs - 1


@jit
def _rates_times_slopes(a, b, out) -> None:
    """out = a^T b: (N_SENSITIVE, N_STATES)^T times (N_SENSITIVE, P), the rates' slopes
    in the parameters; a zero of a skipped (most constants act on one or two states)."""
    out[:, :] = 0.0
    for j in range(N_SENSITIVE):
        for i in range(N_STATES):
            if a[j, i] != 0.0:
                for k in range(b.shape[1]):
                    out[i, k] += a[j, i] * b[j, k]


@jit
def _jacobian_times(jac, s, plus, out) -> None:
    """out = jac s + plus, (N_STATES, P); a zero of jac skipped."""
    for i in range(N_STATES):
        for k in range(s.shape[1]):
            out[i, k] = plus[i, k]
        for j in range(N_STATES):
            if jac[i, j] != 0.0:
                for k in range(s.shape[1]):
                    out[i, k] += jac[i, j] * s[j, k]


@jit
def _lu_solve_columns(m, piv, b) -> None:
    """_lu_solve for every column of b (N_STATES, P) at once, in place."""
    n = N_STATES
    for k in range(n):
        p = piv[k]
        if p != k:
            for col in range(b.shape[1]):
                tmp = b[k, col]
                b[k, col] = b[p, col]
                b[p, col] = tmp
    for i in range(n):
        for j in range(i):
            if m[i, j] != 0.0:
                for col in range(b.shape[1]):
                    b[i, col] -= m[i, j] * b[j, col]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            if m[i, j] != 0.0:
                for col in range(b.shape[1]):
                    b[i, col] -= m[i, j] * b[j, col]
        inv = 1.0 / m[i, i]
        for col in range(b.shape[1]):
            b[i, col] *= inv


@jit
def integrate(y, t0, dt, xs, vs, accs, c, rtol, h, h_max, nominals, out, stats, dc_dp=None, s=None, s_out=None):
    """Advance y in place from t0 over len(xs)-1 sample intervals of dt.

    xs, vs, accs hold the excitation at t0 + k dt, k = 0..n; out, (N_STATES, n + 1) and
    channel-major, receives the state at t0 + k dt in out[:, k], k = 1..n (column 0 is
    the caller's). Returns the step size to continue with. stats counts right-hand-side
    and Jacobian evaluations, steps and rejected steps.

    With dc_dp (N_SENSITIVE, P), s (N_STATES, P) and s_out (P, N_STATES, n + 1), the
    sensitivities dy/dp of P parameters too (the module's docstring): s, the present ones,
    advanced in place, and s_out[k, :, j] those of parameter k at t0 + j dt, j = 1..n.
    Without them numba compiles the loop with the sensitivities' code removed.
    """
    n_out = len(xs) - 1
    if out.shape[0] != N_STATES or out.shape[1] != n_out + 1:
        raise ValueError("integrate: out must be (N_STATES, len(xs)), channel-major")
    f = np.empty(N_STATES)
    ft = np.empty(N_STATES)
    jac = np.empty((N_STATES, N_STATES))
    n_par = 0 if dc_dp is None else dc_dp.shape[1]
    r1 = np.empty((N_STATES, n_par))  # J S + f_p at the step's start: K1's right-hand side, S's slope
    if s is None:
        start_step(y, t0, t0, dt, 0, xs, vs, accs, c, f, ft, jac, stats)
    else:
        x, v, a = _input(t0, t0, dt, 0, xs, vs, accs)
        fc = np.empty((N_SENSITIVE, N_STATES))
        fp = np.empty((N_STATES, n_par))
        evaluate(y, x, v, a, c, f, jac, ft, fc)
        _rates_times_slopes(fc, dc_dp, fp)
        _jacobian_times(jac, s, fp, r1)
        stats[0] += 1
        stats[1] += 1
    return advance_steps(y, f, ft, jac, t0, h, t0, dt, 0, xs, vs, accs, t0 + n_out * dt, True, 0, c, rtol, h_max,
                         nominals, out, stats, dc_dp, s, s_out, r1)[1]


@jit
def start_step(y, t, origin, dt, first, xs, vs, accs, c, f, ft, jac, stats) -> None:
    """The first step's start: the rates f, their time derivative ft and the Jacobian jac
    at the state y at time t (the input as _input's)."""
    x, v, a = _input(t, origin, dt, first, xs, vs, accs)
    evaluate(y, x, v, a, c, f, jac, ft)
    stats[0] += 1
    stats[1] += 1


@jit
def advance_steps(y, f, ft, jac, t, h, origin, dt, first_in, xs, vs, accs, t_end, final, first_out, c, rtol, h_max,
                  nominals, out, stats, dc_dp, s, s_out, r1):
    """The steps from the state y at time t toward the run's end t_end, h the step size
    proposed; f, ft and jac are the rates, their time derivative and the Jacobian at y, and
    all four are advanced in place. Input k (xs, vs, accs) is the run's sample first_in + k,
    at origin + (first_in + k) dt; out's column j is the run's sample first_out + j, column
    0 the caller's (the latest sample written before), and the samples the steps pass go to
    the columns from 1 on. Unless final (the inputs reach t_end), the steps stop before
    one that would need an input beyond the last given, which the caller continues with
    the inputs after it: the steps and their samples are then those of one call over the
    whole run, bit for bit (each time and input interpolated in the run's own numbers).
    Returns the time reached, the step size to continue with, and the samples written.
    dc_dp, s, s_out (integrate's) and r1, J S + f_p at y, for the sensitivities, or None.
    A step whose rates come out NaN is rejected as too long; NaN still at a step of 1e-12 s
    raises FloatingPointError (the step would otherwise shrink, or stall, without end)."""
    n_out = out.shape[1] - 1
    f_start, ft_start, jac_start = f, ft, jac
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

    n_par = 0 if dc_dp is None else dc_dp.shape[1]
    fc = np.empty((N_SENSITIVE, N_STATES))
    fp = np.empty((N_STATES, n_par))
    r_new = np.empty((N_STATES, n_par))
    s_new = np.empty((N_STATES, n_par))
    work = (np.empty((N_STATES, N_STATES)), np.empty(N_STATES, dtype=np.int64), np.empty((N_STATES, n_par)),
            np.empty((N_STATES, n_par)), np.empty((N_STATES, n_par)), np.empty((N_STATES, n_par)), s_new, r_new)

    next_out = 0
    while next_out < n_out:
        h = min(h, h_max, t_end - t)
        if t_end - t - h < 1e-12 * dt:
            h = t_end - t
        if not final and _beyond(t + h, origin, dt, first_in, len(xs)):
            break  # the step is the next call's, h as proposed here (these two lines give it again)
        _factor_step_matrix(jac, h, m, piv)
        for i in range(N_STATES):
            k1[i] = f[i] + GAMMA * h * ft[i]
        _lu_solve(m, piv, k1)
        for i in range(N_STATES):
            y1[i] = y[i] + h * k1[i]
        x, v, a = _input(t + h, origin, dt, first_in, xs, vs, accs)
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
        if err != err:  # NaN: a rate without a value at the stage's state
            if h <= 1e-12:
                raise FloatingPointError("the model's rates are NaN at the present state, however short the step")
            err = math.inf  # rejected: a shorter step may keep the stage inside the laws' domain
        if err <= 1.0 or h <= 1e-12:
            if s is None:
                _evaluate_inlined(y_new, x, v, a, c, f_new, jac_new, ft_new)
            else:
                _evaluate_inlined(y_new, x, v, a, c, f_new, jac_new, ft_new, fc)
                _rates_times_slopes(fc, dc_dp, fp)  # f_p at the step's end (no longer needed at its start)
                _sensitivity_step(s, r1, m, piv, h, fp, jac_new, work)
            stats[0] += 1
            stats[1] += 1
            stats[2] += 1
            t_step_end = t + h
            first = next_out
            while next_out < n_out and origin + (first_out + next_out + 1) * dt <= t_step_end + 1e-9 * dt:
                next_out += 1
            if next_out - first > weights.shape[1]:
                weights = np.empty((4, next_out - first))
            _dense_output(y, f, y_new, f_new, t, h, origin, dt, first_out, first, next_out - first, weights, out)
            if s is not None:
                _dense_sensitivities(s, r1, s_new, r_new, first, next_out - first, weights, s_out)
                s[:, :] = s_new
                r1[:, :] = r_new
            t = t_step_end
            y[:] = y_new
            f, f_new = f_new, f  # the accepted step's evaluation becomes the present one
            ft, ft_new = ft_new, ft
            jac, jac_new = jac_new, jac
        else:
            stats[3] += 1
        h = h * min(5.0, max(0.2, 0.9 / math.sqrt(max(err, 1e-10))))
    f_start[:] = f  # the present evaluation into the caller's arrays (after an odd number of swaps, not them)
    ft_start[:] = ft
    jac_start[:, :] = jac
    return t, h, next_out


@jit
def _sensitivity_step(s, r1, m, piv, h, fp_new, jac_new, work) -> None:
    """The accepted step's sensitivities (the module's docstring): S_new from S and r1 =
    J S + f_p at the step's start, with the step's LU (m, piv) for the first stage and the
    end point's J and f_p (jac_new, fp_new) for the second; r_new = J S_new + f_p at the
    end, the next step's r1 and S's slope there."""
    m1, piv1, fp1, big_k1, s1, big_k2, s_new, r_new = work
    big_k1[:, :] = r1
    _lu_solve_columns(m, piv, big_k1)
    for i in range(N_STATES):
        for k in range(s.shape[1]):
            s1[i, k] = s[i, k] + h * big_k1[i, k]
            fp1[i, k] = fp_new[i, k] - 2.0 * big_k1[i, k]
    _jacobian_times(jac_new, s1, fp1, big_k2)
    _factor_step_matrix(jac_new, h, m1, piv1)
    _lu_solve_columns(m1, piv1, big_k2)
    for i in range(N_STATES):
        for k in range(s.shape[1]):
            s_new[i, k] = s[i, k] + 1.5 * h * big_k1[i, k] + 0.5 * h * big_k2[i, k]
    _jacobian_times(jac_new, s_new, fp_new, r_new)


@jit
def _factor_step_matrix(jac, h, m, piv) -> None:
    """m = I - gamma h jac, LU-factored in place (with piv)."""
    for i in range(N_STATES):
        for j in range(N_STATES):
            m[i, j] = -GAMMA * h * jac[i, j]
        m[i, i] += 1.0
    _lu_factor(m, piv)


@jit
def _dense_sensitivities(s0, r0, s1, r1, first, count, weights, s_out) -> None:
    """_dense_output's Hermite interpolation (its weights, already computed) for every
    parameter's sensitivities: s_out[k, i, first + 1 + j]."""
    for k in range(s0.shape[1]):
        _hermite(s0[:, k], r0[:, k], s1[:, k], r1[:, k], first, count, weights, s_out[k])


@jit
def _dense_output(y0, f0, y1, f1, t, h, origin, dt, first_out, first, count, weights, out) -> None:
    """Cubic Hermite interpolation of the step [t, t+h] at the run's samples first_out + k,
    at origin + (first_out + k) dt, k = first+1 .. first+count, into out[:, k]: the four weights of each sample first
    (into weights, at least count wide), then each state's samples, contiguous in the
    channel-major out, in one loop the compiler vectorises. The squares as products,
    not ** 2 (a libm pow call per sample)."""
    for j in range(count):
        s = (origin + (first_out + first + j + 1) * dt - t) / h
        r = 1.0 - s
        weights[0, j] = (1.0 + 2.0 * s) * (r * r)
        weights[1, j] = s * (r * r) * h
        weights[2, j] = s * s * (3.0 - 2.0 * s)
        weights[3, j] = s * s * (s - 1.0) * h
    _hermite(y0, f0, y1, f1, first, count, weights, out)


@jit_inline
def _hermite(y0, f0, y1, f1, first, count, weights, out) -> None:
    """out[i, first + 1 + j]: the cubic Hermite combination of each state's values and
    slopes at the step's ends with the weights of sample j."""
    for i in range(N_STATES):
        at0, slope0, at1, slope1 = y0[i], f0[i], y1[i], f1[i]
        for j in range(count):
            out[i, first + 1 + j] = (weights[0, j] * at0 + weights[1, j] * slope0 + weights[2, j] * at1
                                     + weights[3, j] * slope1)
