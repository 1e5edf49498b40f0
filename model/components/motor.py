"""Internal-gear hydraulic motor, its inlet hose and outlet (Eqs 17-24).

Flow through the motor (Eq 17) with internal leakage (Eqs 18-19), across the pressure
drop dp = p_motor - p_out that the motor sees:

    Q_m = D_m omega / (2 pi) + K_eff dp,      K_eff = K_lk + k_w omega

K_lk follows Eq 18-19 from a nominal volumetric efficiency at nominal speed and pressure,
written so that eta_v is Q_theoretical / Q_m at nominal conditions (the printed K_HP lacks
the 1/(2 pi) of D_m omega/(2 pi) and the 1/eta_v; see docs/model.md):

    K_lk = D_m omega_nom (1 - eta_v) / (2 pi eta_v dp_nom)

k_w = 0 is the paper's law; k_w > 0 is the `motor_leakage` extension.

Hose loss (Eqs 20-23, Hagen-Poiseuille) on the flow into the motor, with the hose's own
area A_p (the paper prints the check valve's A_cv, which is not the hose):

    p_motor = P_line - R_p Q_m,   R_p = 32 mu L / (D_p^2 A_p),  mu = sigma rho

Motor outlet pressure: constant P_r in the paper (Section 5.3 names this as an error);
here p_out = P_r + p_b0 + r_b Q_m (p_b0 = r_b = 0 is the paper's model, the
`motor_back_pressure` extension otherwise).

Torque (Eq 24): T_m = D_m dp eta_m / (2 pi).

All four relations are linear in Q_m and solved in closed form.

Structural variant (a rig's motor, not the model's; daq/sim/variants.py): Eq 19's leakage
is laminar, K_lk dp. The slip of a gear motor goes through the tooth-tip and side-plate
clearances, long narrow gaps where it is laminar (Poiseuille, proportional to dp), and
across the gear mesh and the ports' relief grooves, short orifice-like paths where it is
turbulent (proportional to sqrt(dp)); the loss models of gear and piston machines carry
both terms (Wilson's laminar slip coefficient and McCandlish and Dorey's turbulent one,
1984). A leakage growing as dp^n with n > 1 (clearances opening with pressure) is the
other candidate; a pressure-balanced gear motor's side plates keep its clearances nearly
constant, so the turbulent part is the one such a motor shows. With the share
``turbulent`` of the leakage at the nominal point (dp_nom, Eq 19) turbulent,

    Q_leak = K_eff l(dp),   l(dp) = (1 - turbulent) dp + turbulent sqrt(dp_nom) r(dp)

with r the regularised root (model/components/orifice.py) laminar below 1 % of dp_nom
(0.4 bar, where the short paths' Reynolds numbers fall) and sgn(dp) sqrt|dp| above: the
same leakage at the nominal point, relatively more at low pressure
(the volumetric efficiency falls less steeply with pressure). The motor's pressure drop
then solves dp = drive - R (Q_geo + K_eff l(dp)), by Newton's method from the leak-free
drop, a fixed number of steps (K_eff l' R is below 0.25 even with the largest back
pressure of the variants: each step squares the error, and a fixed count keeps Q_m a
smooth function of its inputs). turbulent = 0 is Eq 19, computed
in closed form as before.
"""

import math

from model.compiled import jit
from model.components.orifice import regularised_root


def leakage_coefficient(d_m: float, omega_nom: float, eta_v: float, dp_nom: float) -> float:
    """K_lk (m3/(s Pa)) from nominal conditions. Eqs 18-19."""
    return d_m * omega_nom * (1.0 - eta_v) / (2.0 * math.pi * eta_v * dp_nom)


def hose_resistance(sigma: float, rho: float, length: float, a_p: float) -> float:
    """Hagen-Poiseuille resistance R_p (Pa s/m3) of the hose. Eqs 20-23."""
    d_p = math.sqrt(4.0 * a_p / math.pi)
    return 32.0 * sigma * rho * length / (d_p * d_p * a_p)


@jit
def motor_flow(
    p_line: float, omega: float, p_return: float, d_m: float, k_lk: float, k_w: float,
    r_p: float, p_b0: float, r_b: float,
) -> tuple[float, float, float, float, float, float]:
    """Q_m, dQ_m/dP_line, dQ_m/domega, dp across the motor, d(dp)/dP_line, d(dp)/domega."""
    k_eff = k_lk + k_w * omega
    r_total = r_p + r_b
    drive = p_line - p_return - p_b0
    den = 1.0 + k_eff * r_total
    q = (geometric_flow(omega, d_m) + k_eff * drive) / den
    dq_dp = k_eff / den
    dq_dw = (d_m / (2.0 * math.pi) + k_w * drive - q * k_w * r_total) / den
    dp = drive - r_total * q
    return q, dq_dp, dq_dw, dp, 1.0 - r_total * dq_dp, -r_total * dq_dw


NEWTON_STEPS = 3
"""Newton steps of the turbulent-leakage variant's drop: the leak-free start is K_eff l R
(at most ~4 % of the drop) off, three steps take it below round-off."""
LEAK_TRANSITION = 0.01
"""The turbulent leakage's laminar-turbulent transition, a share of dp_nom."""


@jit
def leakage_shape(dp: float, turbulent: float, dp_nom: float) -> tuple[float, float]:
    """l(dp) (Pa) of the leakage Q_leak = K_eff l(dp) and dl/d(dp): dp for Eq 19, the
    share ``turbulent`` of it at dp_nom turbulent (module docstring)."""
    if turbulent == 0.0:
        return dp, 1.0
    r, dr = regularised_root(dp, LEAK_TRANSITION * dp_nom)
    root_nom = math.sqrt(dp_nom)
    return (1.0 - turbulent) * dp + turbulent * root_nom * r, (1.0 - turbulent) + turbulent * root_nom * dr


@jit
def motor_flow_turbulent(
    p_line: float, omega: float, p_return: float, d_m: float, k_lk: float, k_w: float,
    r_p: float, p_b0: float, r_b: float, turbulent: float, dp_nom: float,
) -> tuple[float, float, float, float, float, float]:
    """``motor_flow`` with the leakage K_eff l(dp) of ``leakage_shape`` (the structural
    variant): Q_m, dQ_m/dP_line, dQ_m/domega, dp, d(dp)/dP_line, d(dp)/domega."""
    if turbulent == 0.0:
        return motor_flow(p_line, omega, p_return, d_m, k_lk, k_w, r_p, p_b0, r_b)
    k_eff = k_lk + k_w * omega
    r_total = r_p + r_b
    drive = p_line - p_return - p_b0
    q_geo = geometric_flow(omega, d_m)
    dp = drive - r_total * q_geo
    for _ in range(NEWTON_STEPS):
        leak, dleak = leakage_shape(dp, turbulent, dp_nom)
        dp -= (dp - drive + r_total * (q_geo + k_eff * leak)) / (1.0 + r_total * k_eff * dleak)
    leak, dleak = leakage_shape(dp, turbulent, dp_nom)
    q = q_geo + k_eff * leak
    den = 1.0 + k_eff * dleak * r_total
    dq_dp = k_eff * dleak / den
    dq_dw = (d_m / (2.0 * math.pi) + k_w * leak) / den
    return q, dq_dp, dq_dw, dp, 1.0 - r_total * dq_dp, -r_total * dq_dw


@jit
def motor_flow_slopes(
    omega: float, k_lk: float, k_w: float, r_p: float, r_b: float, q: float, dp: float,
    turbulent: float, dp_nom: float,
) -> tuple[float, float, float, float]:
    """d Q_m / d K_eff, d dp / d K_eff, d Q_m / d R and d dp / d R of ``motor_flow`` (R
    the resistance in series, r_p + r_b), from its Q_m and dp (``motor_flow_turbulent``'s
    with its leakage shape l: dp and 1 for Eq 19): the parameter sensitivities of the
    leakage and back-pressure laws (model/sensitivity.py). The leakage terms K_lk and k_w
    enter through K_eff = K_lk + k_w omega."""
    k_eff = k_lk + k_w * omega
    r_total = r_p + r_b
    leak, dleak = leakage_shape(dp, turbulent, dp_nom)
    den = 1.0 + k_eff * dleak * r_total
    dq_dk = leak / den
    dq_dr = -q * k_eff * dleak / den
    return dq_dk, -r_total * dq_dk, dq_dr, -q - r_total * dq_dr


@jit
def geometric_flow(omega: float, d_m: float) -> float:
    """Flow the motor's displacement sweeps (m3/s) at shaft speed omega (rad/s), D_m the
    displacement per revolution (m3/rev). Eq 17 without its leakage."""
    return d_m * omega / (2.0 * math.pi)


@jit
def torque_per_pressure(d_m: float, eta_m: float) -> float:
    """dT_m/d(dp) (N m/Pa): D_m eta_m / (2 pi). Eq 24."""
    return d_m * eta_m / (2.0 * math.pi)


@jit
def motor_torque(dp: float, d_m: float, eta_m: float) -> float:
    """Motor shaft torque T_m (N m) across the pressure drop dp (Pa), D_m in m3/rev,
    eta_m the mechanical efficiency. Eq 24. dp may be an array."""
    return torque_per_pressure(d_m, eta_m) * dp
