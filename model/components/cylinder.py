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
"""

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
