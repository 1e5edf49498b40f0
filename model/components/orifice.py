"""Regularised turbulent orifice law (Eqs 8, 9 and 15 of the paper, made robust).

The paper's orifices follow Q = C A sgn(dp) sqrt(2|dp|/rho), whose slope is infinite at
dp = 0: an implicit solver chatters there. As fluid-power simulators do (Simscape's
orifice, Modelica's regRoot) the square root is replaced by

    Q = C A sqrt(2/rho) * dp / (dp^2 + p_t^2)^(1/4)

which is laminar (linear) for |dp| << p_t and turbulent (sqrt) for |dp| >> p_t.
"""

import math

from model.compiled import jit


@jit
def regularised_root(dp: float, p_t: float) -> tuple[float, float]:
    """dp/(dp^2+p_t^2)^(1/4) and its derivative d/d(dp)."""
    s = dp * dp + p_t * p_t
    q = 1.0 / math.sqrt(math.sqrt(s))  # s**-0.25, several times cheaper than pow
    return dp * q, (0.5 * dp * dp + p_t * p_t) * q / s


@jit
def orifice_flow(dp: float, gain: float, p_t: float) -> tuple[float, float]:
    """Flow (m3/s) and its derivative through an orifice of gain C*A*sqrt(2/rho)."""
    r, dr = regularised_root(dp, p_t)
    return gain * r, gain * dr
