"""The double-acting single-rod cylinder driven by the simulator (Eqs 1-7).

Sign convention: displacement x from mid-stroke and velocity v = dx/dt are positive in
compression (the cap-end volume shrinks).

Eqs 4-5 print one pair of volume formulas per stroke, and with Table 2's V_ic, V_ir they
are not one continuous function of x. The physical reading, used here, is one geometry
for both strokes with V_ic and V_ir as the chambers' dead volumes:

    V_cap = A_cap (S0 - x) + V_ic + V_cyd,    V_rod = A_rod (S0 + x) + V_ir + V_cyd

Eq 6-7 (force and input power): the force on the rod is P_cap A_cap - P_rod A_rod -
P_atm (A_cap - A_rod), which with gauge pressures p is exactly p_cap A_cap - p_rod A_rod;
input power is F v. The paper's P_in = (P_cap A_cap + P_rod A_rod)|v| adds the refilling
chamber's pressure instead of subtracting it; F v is the power the actuator delivers.

The swept flow (Fig 18's Q_T) is the flow the piston drives out of the chamber it shrinks:
A_cap v in compression (v > 0), -A_rod v = A_rod |v| in extension. The motor's
volumetric efficiency divides the motor's flow by it (model/etav.py, the summary's eta_v).
"""

import numpy as np

from model.compiled import jit


@jit
def chamber_volumes(x: float, a_cap: float, a_rod: float, s0: float, v_ic: float, v_ir: float, v_cyd: float) -> tuple[float, float]:
    """Cap-end and rod-end chamber volumes (m3). Eqs 4-5, continuous form."""
    return a_cap * (s0 - x) + v_ic + v_cyd, a_rod * (s0 + x) + v_ir + v_cyd


@jit
def force(p_cap_gauge: float, p_rod_gauge: float, a_cap: float, a_rod: float) -> float:
    """Absorber force on the actuator (N), + in compression. Eq 6."""
    return p_cap_gauge * a_cap - p_rod_gauge * a_rod


@jit
def displaced_flows(v: float, a_cap: float, a_rod: float) -> tuple[float, float]:
    """Volume rates the piston forces out of the cap and rod chambers (m3/s). Eqs 10-11."""
    return a_cap * v, -a_rod * v


@jit
def swept_flow(v: float, a_cap: float, a_rod: float) -> float:
    """The flow the piston sweeps out (m3/s, Fig 18's Q_T) at velocity v (m/s, + in
    compression), cap-end area a_cap and rod-end annulus a_rod (m2): A_cap v or -A_rod v."""
    return a_cap * v if v > 0 else -a_rod * v


@jit
def swept_flow_array(v: np.ndarray, a_cap: float, a_rod: float, out: np.ndarray | None = None) -> np.ndarray:
    """``swept_flow`` at every velocity (m/s) of the array v, into out (a new array if
    None): the law's array form, a compiled loop over it (Fig 18)."""
    q = np.empty_like(v) if out is None else out
    for k in range(v.size):
        q[k] = swept_flow(v[k], a_cap, a_rod)
    return q
