"""Permanent-magnet generator with built-in rectifier, as an equivalent DC machine, and
the electronic load (Eqs 27-31).

    T_l = k_T I,   E = k_V omega                                    (Eqs 27-28)
    L_in dI/dt = E - (R_in + R_L) I - V_d tanh(I / I_d)             (Eq 29)
    U = R_L I,   P_reg = I^2 R_L,   eta_reg = P_reg / P_in          (Eqs 30-31)

V_d = 0 is the paper's model; V_d > 0 is the `rectifier_drop` extension (the forward drop
of the rectifier's diodes, smoothed at zero current). Open circuit: I = 0, U = E.
"""

import math

from model.compiled import jit


@jit
def emf(omega: float, k_v: float) -> float:
    """Back-EMF E (V) at shaft speed omega (rad/s), k_V in V s/rad. Eq 28."""
    return k_v * omega


@jit
def _drop_shape(current: float, v_d: float, i_d: float) -> float:
    """tanh(I / I_d), the smoothed sign of the rectifier's drop; 0 (not evaluated) when
    V_d = 0, where it is multiplied by 0: the paper's model pays no tanh per sample."""
    return math.tanh(current / i_d) if v_d != 0.0 else 0.0


@jit
def rectifier_drop(current: float, v_d: float, i_d: float) -> float:
    """The rectifier's forward drop V_d tanh(I / I_d) (V). Eq 29's extension."""
    return v_d * _drop_shape(current, v_d, i_d)


@jit
def circuit_balance(omega: float, current: float, di_dt: float, k_v: float, r_total: float, l_in: float, v_d: float,
                    i_d: float) -> float:
    """What Eq 29 leaves of the circuit's voltages (V): E - (R_in + R_L) I - V_d tanh(I / I_d)
    - L_in dI/dt, at speed omega (rad/s), current I (A) and its rate (A/s), k_V in V s/rad,
    r_total = R_in + R_L (ohm), L_in (H), V_d (V), I_d (A). The simulator solves it for dI/dt
    (``current_rate``); the diagnosis evaluates it on measured signals
    (model/diagnosis/balances.py)."""
    return emf(omega, k_v) - r_total * current - rectifier_drop(current, v_d, i_d) - l_in * di_dt


@jit
def current_rate(omega: float, current: float, k_v: float, r_total: float, l_in: float, v_d: float, i_d: float) -> tuple[float, float, float]:
    """dI/dt (A/s) that closes ``circuit_balance``, its d/domega and d/dI. Eq 29."""
    th = _drop_shape(current, v_d, i_d)
    rate = circuit_balance(omega, current, 0.0, k_v, r_total, l_in, v_d, i_d) / l_in
    return rate, k_v / l_in, -(r_total + v_d * (1.0 - th * th) / i_d) / l_in


@jit
def current_rate_slopes(omega: float, current: float, l_in: float, i_d: float) -> tuple[float, float, float]:
    """d(dI/dt) / d k_V, / d R (R_in + R_L) and / d V_d of ``current_rate``: the
    parameter sensitivities of Eq 29 (model/sensitivity.py), the drop's also at V_d = 0."""
    return omega / l_in, -current / l_in, -math.tanh(current / i_d) / l_in


@jit
def load_torque(current: float, k_t: float) -> float:
    """Electromagnetic torque on the shaft (N m). Eq 27."""
    return k_t * current
