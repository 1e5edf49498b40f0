"""Gas-charged diaphragm accumulator at the high-pressure line (Eqs 12-15).

Adiabatic gas, P V_gas^k = P_pc V_c^k (absolute pressures), with the liquid on the other
side of the diaphragm at the gas pressure. The paper prints V_f = V_c (1 - P_pc/P_f)^(1/k)
and dP_f/dt = -k P_f Q_acc / V_t; the adiabatic law gives instead (used here, see
docs/model.md):

    V_f = V_c (1 - (P_pc/P)^(1/k))                    liquid volume, 0 below pre-charge
    dV_f/dP = V_c P_pc^(1/k) / (k P^(1+1/k))          gas compliance

The accumulator's liquid node is written as a compliance C(P) = dV/dP: the gas one above
the pre-charge, switched on smoothly over a small band (the diaphragm lifting off its
seat, a smooth clamp of V_f at 0), plus the liquid compressibility of the port's dead
volume V_agd (Table 2: 1 % of V_c). The port is an orifice (Eq 15):

    Q_acc = C_q A_acc sgn(P_m - P) sqrt(2 |P_m - P| / rho)   (regularised)

Structural variant (a rig's accumulator, not the model's; daq/sim/variants.py): Eqs 12-13
take the whole shell volume V_c as gas at the pre-charge. In a diaphragm or bladder
accumulator the gas never has all of it: the diaphragm's own volume, and oil trapped on
its gas side (seeped past it, or held in its folds) that never empties, take a share
phi = `acc_gas_dead_fraction` of the shell. The gas law then acts on V_c (1 - phi):
every V_c above is the gas volume at pre-charge, which model/system.py's build_constants
writes as c.v_c (phi = 0 gives V_c itself, the model's law); the port's liquid dead volume
V_agd stays the shell's 1 %. A stiffer accumulator, by 1/(1 - phi).
"""

from model.compiled import jit
from model.components.check_valve import _smoothstep


@jit
def gas_compliance(p: float, v_c: float, p_pc: float, k: float) -> tuple[float, float]:
    """dV_f/dP of the adiabatic gas (m3/Pa) above pre-charge and its derivative, at absolute
    pressure p (Pa), gas volume v_c (m3) at the absolute pre-charge p_pc (Pa), index k (1)."""
    c = v_c * (p_pc / p) ** (1.0 / k) / (k * p)  # one pow: V_c P_pc^(1/k) / (k P^(1+1/k))
    return c, -(1.0 + 1.0 / k) * c / p


@jit
def compliance(
    p: float, beta: float, dbeta: float, v_c: float, v_dead: float, p_pc: float, k: float, band: float,
    band_below: float,
) -> tuple[float, float]:
    """Total liquid-side compliance C(P) (m3/Pa) and dC/dP.

    Eq 12's step at the pre-charge is a smoothstep over `band` (Pa), of which the fraction
    `band_below` lies below P_pc: 0 switches the gas on one-sidedly above the pre-charge,
    0.5 centres the switch on it.
    """
    w, dw = _smoothstep((p - p_pc) / band + band_below)
    cg, dcg = gas_compliance(p, v_c, p_pc, k)
    c = v_dead / beta + w * cg
    dc = -v_dead * dbeta / (beta * beta) + dw / band * cg + w * dcg
    return c, dc


@jit
def compliance_slopes(p: float, v_c: float, p_pc: float, k: float, band: float,
                      band_below: float) -> tuple[float, float, float, float]:
    """d C / d P_pc, d C / d band, d C / d band_below and d C / d V_c (m3/Pa per Pa, per Pa,
    per 1, per m3) of ``compliance``: the parameter sensitivities of the switch-on and of
    the gas volume (model/sensitivity.py; the gas compliance is linear in V_c)."""
    u = (p - p_pc) / band + band_below
    w, dw = _smoothstep(u)
    cg = gas_compliance(p, v_c, p_pc, k)[0]
    return -dw / band * cg + w * cg / (k * p_pc), -dw * (p - p_pc) / (band * band) * cg, dw * cg, w * cg / v_c


@jit
def liquid_volume_precharge_slope(p: float, v_c: float, p_pc: float, k: float) -> float:
    """d V_f / d P_pc (m3/Pa) of ``liquid_volume_and_slope``, 0 below the pre-charge."""
    if p <= p_pc:
        return 0.0
    return -v_c * (p_pc / p) ** (1.0 / k) / (k * p_pc)


@jit
def log_pressure_rate(p: float, c: float, dc: float, q_acc: float) -> tuple[float, float, float]:
    """d(ln P)/dt = Q_acc / (P C(P)), its partial d/d(ln P) at fixed Q_acc, and d/dQ_acc."""
    h = 1.0 / (p * c)
    dh_dy = -(c + p * dc) * h * h * p
    return q_acc * h, q_acc * dh_dy, h


@jit
def liquid_volume_and_slope(p: float, v_c: float, p_pc: float, k: float) -> tuple[float, float]:
    """Liquid volume V_f (m3, Eqs 12-13, the printed step at P_pc) and dV_f/dP (m3/Pa) at
    absolute pressure p (Pa), gas volume v_c (m3) at the absolute pre-charge p_pc (Pa),
    adiabatic index k (1)."""
    if p <= p_pc:
        return 0.0, 0.0
    return v_c * (1.0 - (p_pc / p) ** (1.0 / k)), gas_compliance(p, v_c, p_pc, k)[0]


@jit
def liquid_volume(p: float, v_c: float, p_pc: float, k: float) -> float:
    """Liquid volume V_f in the accumulator (m3) of ``liquid_volume_and_slope``. Eqs 12-13."""
    return liquid_volume_and_slope(p, v_c, p_pc, k)[0]
