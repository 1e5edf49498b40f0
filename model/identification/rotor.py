"""The shaft's torque balance shared by the friction, torque-constant and inertia fits.

    T_m = D_m (P_m - P_loss) eta_m / (2 pi)                             (Eq 24)
    J_t domega/dt = T_m - k_T I - C_v omega                           (Eqs 25-27, 38)

The motor-inlet transducer sits downstream of the hose, so P_m - P_loss is the measured
p_motor_pa; the motor's outlet is at the return pressure, a fixed parameter
(return_gauge_pa), both gauge. Each fit solves the balance for one term with the others
given: a line through the origin, its interval widened, to first order, by the given
terms' own intervals (so alternating the three fits converges to consistent values and
honest intervals).

Identifiability: the return pressure enters T_m as a constant torque D_m P_r / (2 pi)
(0.13 N m per bar), indistinguishable from a Coulomb friction torque at positive speed;
it is therefore not fitted but taken from the parameter set, and an error in it biases
C_v and k_T. eta_m is lumped into C_v, as in the paper (Eqs 33-37).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from model.components import motor
from model.identification.estimate import Estimate
from model.identification.records import RunRecord
from model.identification.statistics import ci95_from_jacobian, stacked

Known = Estimate | float
TERMS = {"k_t": "current_a", "c_v_nm_s_rad": "speed_rad_s", "j_t_kg_m2": "speed_rate_rad_s2"}
"""Each unknown of the balance and the signal it multiplies."""
UNITS = {"k_t": "N*m/A", "c_v_nm_s_rad": "N*m*s/rad", "j_t_kg_m2": "kg*m2"}


def motor_torque_nm(p_motor_pa: np.ndarray, return_gauge_pa: float, d_m_m3_rev: float, eta_m: float = 1.0) -> np.ndarray:
    """Motor shaft torque from the measured inlet pressure (Eq 24), gauge pressures."""
    return motor.motor_torque(np.asarray(p_motor_pa, dtype=float) - return_gauge_pa, d_m_m3_rev, eta_m)


def balance_columns(record: RunRecord, samples: slice | np.ndarray, *, d_m_m3_rev: float,
                    return_gauge_pa: float, eta_m: float) -> dict[str, np.ndarray]:
    """T_m and the balance's signals on the chosen samples (I = 0 without a current channel)."""
    ch = record.channels
    speed = ch["speed_rad_s"][samples]
    current = ch["current_a"][samples] if "current_a" in ch and record.load_ohm else np.zeros_like(speed)
    return {
        "torque_nm": motor_torque_nm(ch["p_motor_pa"][samples], return_gauge_pa, d_m_m3_rev, eta_m),
        "speed_rad_s": speed, "speed_rate_rad_s2": ch["speed_rate_rad_s2"][samples], "current_a": current,
    }


def solve_term(parts: Sequence[Mapping[str, np.ndarray]], unknown: str, known: Mapping[str, Known]) -> tuple[Estimate, np.ndarray, np.ndarray]:
    """The unknown term's coefficient with the known ones moved to the torque side.

    Returns the estimate, the regressor and the target (T_m minus the known terms).
    """
    names = [TERMS[unknown], "torque_nm", *(TERMS[n] for n in known)]
    columns, blocks = stacked([[p[name] for name in names] for p in parts])
    x, torque, others = columns[0], columns[1], columns[2:]
    target = torque - sum((_value(k) * z for k, z in zip(known.values(), others)), np.zeros_like(torque))
    xx = float(x @ x)
    value = float(x @ target) / xx
    residuals = target - value * x
    lo, hi = ci95_from_jacobian([value], -x[:, None], [residuals[b] for b in blocks])[0]
    half = (hi - lo) / 2.0
    for k, z in zip(known.values(), others):
        half = math.hypot(half, float(x @ z) / xx * _half_width(k))
    return Estimate(value, (value - half, value + half), UNITS[unknown]), x, target


def _value(k: Known) -> float:
    return k.value if isinstance(k, Estimate) else float(k)


def _half_width(k: Known) -> float:
    return (k.ci95[1] - k.ci95[0]) / 2.0 if isinstance(k, Estimate) else 0.0
