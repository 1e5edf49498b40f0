"""The shaft's torque balance shared by the friction, torque-constant and inertia fits.

    T_m = D_m (P_m - P_r) eta_m / (2 pi)                                (Eq 24)
    J_t domega/dt = T_m - k_T I - C_v omega - T_c sgn(omega)         (Eqs 25-27, 38)

The motor-inlet transducer sits downstream of the hose, so P_m is the measured
p_motor_pa; the motor's outlet is at the return pressure P_r (return_gauge_pa), both
gauge. T_c is a Coulomb torque (the shaft_misalignment mechanism; 0 in the paper).

Identifiability: P_r enters T_m as the constant torque D_m P_r eta_m / (2 pi), 0.13 N m
per bar, which the balance cannot tell from T_c at positive speed. The balance is
therefore written with the gauge-pressure torque D_m P_m eta_m / (2 pi) on the left and
one constant torque T_0 = T_c + D_m P_r eta_m / (2 pi) among the terms: the open-circuit
fit estimates T_0 as the intercept of Fig 6's line where the runs span a wide speed
range; P_r comes from the chamber pressures (return_pressure.py), and T_c = T_0 - that.
The loaded fits use T_0 as it is, so an error in P_r biases neither k_T nor J_t.

Each fit solves the balance for its own terms with the others given, as bounded linear
least squares (the parameters' physical ranges), its interval the wider of the within-
and between-run intervals (statistics.ci95) and widened, to first order, by the given
terms' own intervals (so alternating the fits converges to consistent values and honest
intervals). eta_m is lumped into C_v, as in the paper (Eqs 33-37).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import cast

import numpy as np

from model.components import motor
from model.identification.estimate import Bounds, Estimate, bounded_estimate
from model.identification.records import RunRecord
from model.identification.statistics import bounded_lstsq, ci95, stacked

Known = Estimate | float
TERMS = {
    "k_t": "current_a", "c_v_nm_s_rad": "speed_rad_s", "j_t_kg_m2": "speed_rate_rad_s2",
    "constant_torque_nm": "speed_sign",
}
"""Each term of the balance and the signal it multiplies."""
UNITS = {"k_t": "N*m/A", "c_v_nm_s_rad": "N*m*s/rad", "j_t_kg_m2": "kg*m2", "constant_torque_nm": "N*m"}
CONSTANT_TORQUE_RANGE_NM = (-10.0, 10.0)
"""T_0 may be negative (P_r below atmosphere cannot be, but an error elsewhere can)."""


def motor_torque_nm(p_motor_pa: np.ndarray, return_gauge_pa: float, d_m_m3_rev: float, eta_m: float = 1.0) -> np.ndarray:
    """Motor shaft torque from the measured inlet pressure (Eq 24), gauge pressures."""
    # Annotated for the compiled right-hand side's scalars; numba compiles it for an array too.
    torque = cast(Callable[[np.ndarray, float, float], np.ndarray], motor.motor_torque)
    return torque(np.asarray(p_motor_pa, dtype=float) - return_gauge_pa, d_m_m3_rev, eta_m)


def return_torque_nm(return_gauge_pa: float, d_m_m3_rev: float, eta_m: float = 1.0) -> float:
    """The constant torque the return pressure takes off the motor (Eq 24)."""
    return float(motor.motor_torque(return_gauge_pa, d_m_m3_rev, eta_m))


def balance_columns(record: RunRecord, samples: slice | np.ndarray, *, d_m_m3_rev: float,
                    eta_m: float) -> dict[str, np.ndarray]:
    """The gauge-pressure torque and the balance's signals on the chosen samples (I = 0
    without a current channel)."""
    ch = record.channels
    speed = ch["speed_rad_s"][samples]
    current = ch["current_a"][samples] if "current_a" in ch and record.load_ohm else np.zeros_like(speed)
    return {
        "torque_nm": motor_torque_nm(ch["p_motor_pa"][samples], 0.0, d_m_m3_rev, eta_m),
        "speed_rad_s": speed, "speed_rate_rad_s2": ch["speed_rate_rad_s2"][samples], "current_a": current,
        "speed_sign": np.sign(speed),
    }


def solve_terms(
    parts: Sequence[Mapping[str, np.ndarray]], unknowns: Sequence[str], known: Mapping[str, Known],
    bounds: Bounds,
) -> tuple[dict[str, Estimate], np.ndarray, np.ndarray]:
    """The unknown terms' coefficients with the known ones moved to the torque side.

    Returns the estimates, the regressors (samples x unknowns) and the target (the
    gauge-pressure torque less the known terms).
    """
    names = [*(TERMS[u] for u in unknowns), "torque_nm", *(TERMS[n] for n in known)]
    columns, blocks = stacked([[p[name] for name in names] for p in parts])
    p = len(unknowns)
    x = np.column_stack(columns[:p])
    torque, others = columns[p], columns[p + 1:]
    target = torque - sum((_value(k) * z for k, z in zip(known.values(), others)), np.zeros_like(torque))
    ranges = [_range(u, bounds) for u in unknowns]
    values = bounded_lstsq(x, target, ([r[0] for r in ranges], [r[1] for r in ranges]))
    residuals = target - x @ values
    intervals = ci95(values, -x, [residuals[b] for b in blocks])
    half = np.array([(hi - lo) / 2.0 for lo, hi in intervals])
    pinv = np.linalg.pinv(x)
    for k, z in zip(known.values(), others):
        half = np.hypot(half, pinv @ z * _half_width(k))
    estimates = {u: bounded_estimate(u, float(v), (float(v - h), float(v + h)), UNITS[u], bounds)
                 for u, v, h in zip(unknowns, values, half)}
    return estimates, x, target


def _range(name: str, bounds: Bounds) -> tuple[float, float]:
    if name == "constant_torque_nm":
        return CONSTANT_TORQUE_RANGE_NM
    return bounds.get(name, (-np.inf, np.inf))


def _value(k: Known) -> float:
    return k.value if isinstance(k, Estimate) else float(k)


def _half_width(k: Known) -> float:
    return k.half_width if isinstance(k, Estimate) else 0.0
