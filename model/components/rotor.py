"""The shaft carrying motor and generator (Eqs 24-26).

    J_t domega/dt = T_m - T_l - T_rf,    T_rf = C_v omega                 (Eqs 25-26)

C_v lumps the motor's internal viscous drag with the bearings' (Section 4.1, Eqs 33-37).
Two extensions add to T_rf: a Coulomb torque T_c tanh(omega/omega_c) from misaligned
shafts (`shaft_misalignment`, Section 5.3), and a windage-type c_w omega|omega|.
"""

import math

from model.compiled import jit


@jit
def friction_torque(omega: float, c_v: float, t_c: float, omega_c: float, c_w: float) -> tuple[float, float]:
    """Resisting torque T_rf (N m) and dT_rf/domega. The Coulomb term's tanh is not
    evaluated when T_c = 0 (the paper's model), where it is multiplied by 0."""
    th = math.tanh(omega / omega_c) if t_c != 0.0 else 0.0
    t = c_v * omega + t_c * th + c_w * omega * abs(omega)
    return t, c_v + t_c * (1.0 - th * th) / omega_c + 2.0 * c_w * abs(omega)


@jit
def friction_slopes(omega: float, omega_c: float) -> tuple[float, float, float]:
    """d T_rf / d C_v, / d T_c and / d c_w of ``friction_torque``: the parameter
    sensitivities of Eq 26 and its extensions (model/sensitivity.py), also at T_c = 0."""
    return omega, math.tanh(omega / omega_c), omega * abs(omega)


@jit
def torque_balance(t_motor: float, t_load: float, t_friction: float, j_t: float, domega_dt: float) -> float:
    """What Eq 26 leaves of the shaft's torques (N m): T_m - T_l - T_rf - J_t domega/dt, all
    torques in N m, J_t in kg m2, domega/dt in rad/s2. The simulator solves it for the
    acceleration (``angular_acceleration``); the diagnosis evaluates it on measured signals
    (model/diagnosis/balances.py), so both read the same equation."""
    return t_motor - t_load - t_friction - j_t * domega_dt


@jit
def angular_acceleration(t_motor: float, t_load: float, t_friction: float, j_t: float) -> float:
    """domega/dt (rad/s2) that closes ``torque_balance``. Eq 26."""
    return torque_balance(t_motor, t_load, t_friction, j_t, 0.0) / j_t
