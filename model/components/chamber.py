"""Compressible volumes: the cylinder chambers and the motor node (Eqs 10, 11, 16).

    dP/dt = beta(P) (Q_net - dV/dt) / V         (Q_net: inflows minus outflows)

The states are y = ln P (absolute pressure), so a pressure can never become negative and
a refilling chamber whose Boes modulus falls with pressure approaches vacuum smoothly, as
a cavitating chamber does:

    dy/dt = (beta(P)/P) (Q_net - dV/dt) / V
"""

from model.compiled import jit


@jit
def volume_balance(q_in: float, volume: float, beta: float, dp_dt: float) -> float:
    """What Eqs 10, 11 and 16 leave of a volume's flows (m3/s): Q_net - V / beta dP/dt, with
    q_in = Q_net the net inflow including the piston's displacement (m3/s), V (m3), beta (Pa)
    and dP/dt (Pa/s). The simulator solves it for the pressure's rate
    (``log_pressure_rate``); the diagnosis evaluates it on measured signals
    (model/diagnosis/balances.py), so both read the same equation. At a zero rate it is
    the net inflow itself, also where beta is 0 (a chamber drawn to vacuum, whose V / beta
    is infinite: times the zero rate that would be NaN, and the solved rate with it)."""
    if dp_dt == 0.0:
        return q_in
    return q_in - volume / beta * dp_dt


@jit
def log_pressure_rate(p: float, beta: float, dbeta: float, q_in: float, volume: float) -> tuple[float, float, float]:
    """dy/dt with y = ln p that closes ``volume_balance``, its partial d/dy at fixed q_in,
    and d/d(q_in).

    q_in is the net volume inflow including the piston's displacement (m3/s).
    """
    b = beta / p
    db_dy = dbeta - b  # d(beta/p)/dp * p
    rate = b * volume_balance(q_in, volume, beta, 0.0) / volume
    return rate, db_dy * q_in / volume, b / volume
