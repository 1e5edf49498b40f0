"""Check valves of the hydraulic rectifier (Eqs 8-9).

Eq 8/9: Q = C_d A_cv sgn(dp - P_cv) sqrt(2|dp - P_cv|/rho) when dp > P_cv, else 0, with
dp the pressure difference across the valve and P_cv the spring preload.

Departures, for robustness (see docs/model.md): the square root is the regularised
orifice law (model/components/orifice.py); the valve opens smoothly over the first p_t
above its preload (a cubic smoothstep on the opening, so the flow is C1 at cracking); a
closed valve leaks laminarly with conductance g_leak in both directions, as Simscape's
leakage area does.

Structural variant (a rig's valve, not the model's; daq/sim/variants.py): a spring-loaded
poppet opens progressively, its lift (and flow area) growing with the pressure above
cracking until it is fully open some tenths of a bar higher (the valve's "pressure
override"), where Eqs 8-9 open it fully at P_cv. With the share ``progressive`` of the
opening law taken by that curve,

    s(x) = (1 - progressive) smoothstep(x / p_t) + progressive tanh(x / w),   x = dp - P_cv

the open fraction of A_cv: area linear in x near cracking (slope 1/w), full open a few w
above it, smooth everywhere (tanh: no kink at full open for the integrator to step on).
progressive = 0 is the model's law, computed as before.
"""

import math

from model.compiled import jit, jit_inline
from model.components.orifice import regularised_root


@jit_inline
def is_open(dp: float, p_cv: float) -> bool:
    """Past its preload (Eqs 8-9: dp > P_cv); False for NaN."""
    return dp - p_cv > 0.0


@jit_inline
def shut_flow(dp: float, g_leak: float) -> float:
    """A valve's laminar leak (m3/s), all that flows while it is shut."""
    return g_leak * dp


@jit
def _smoothstep(u: float) -> tuple[float, float]:
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u)


@jit
def opening(x: float, p_t: float, progressive: float, width: float) -> tuple[float, float]:
    """The open fraction s of the valve's area at x = dp - P_cv > 0 (Pa) above cracking,
    and ds/dx (1/Pa): the smoothstep over p_t (Eqs 8-9, regularised), the share
    ``progressive`` of it a poppet's progressive opening tanh(x / width) (module docstring)."""
    s, ds = _smoothstep(x / p_t)
    ds = ds / p_t
    if progressive != 0.0:
        th = math.tanh(x / width)
        s = (1.0 - progressive) * s + progressive * th
        ds = (1.0 - progressive) * ds + progressive * (1.0 - th * th) / width
    return s, ds


@jit
def check_valve_flow(dp: float, gain: float, p_cv: float, p_t: float, g_leak: float, progressive: float,
                     width: float) -> tuple[float, float]:
    """Flow (m3/s, + in the valve's forward direction) and d(flow)/d(dp). Eqs 8-9, the
    opening law ``opening`` (progressive = 0: the model's smoothstep over p_t; width, Pa,
    the progressive curve's). Shut (not ``is_open``) the flow is ``shut_flow`` alone, which
    the channel kernel takes for a chunk of samples all shut (model/law_branches.py reads
    that branch from here)."""
    x = dp - p_cv
    q = shut_flow(dp, g_leak)
    dq = g_leak
    if is_open(dp, p_cv):
        s, ds = opening(x, p_t, progressive, width)
        r, dr = regularised_root(x, p_t)
        q += gain * s * r
        dq += gain * (ds * r + s * dr)
    return q, dq



@jit_inline
def preload_slope(dq: float, g_leak: float) -> float:
    """d(flow)/d(P_cv) (m3/(s Pa)) from ``check_valve_flow``'s d(flow)/d(dp): the open
    part depends on dp - P_cv alone, the leak on dp alone."""
    return g_leak - dq
