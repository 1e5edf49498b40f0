"""Viscous friction C_v from open-circuit runs (Section 4.1, Eqs 33-37, Fig 6).

With the circuit open (I = 0) the motor's torque only turns the shaft against friction:

    T_m - J_t domega/dt = T_rf = T_c + C_v omega                      (Eqs 35-37)

T_m from the measured motor pressure (Eq 24), against the measured speed. The paper fits
a line through the origin whose slope is C_v, which lumps the motor's internal viscous
drag with the bearings' (Eq 34). A Coulomb torque T_c (shaft misalignment) would then
go into C_v; so where the open-circuit runs span a wide speed range (the paper's Fig 6:
447-1698 rpm, max/min >= WIDE_SPEED_RATIO) the line gets an intercept, the constant
torque T_0 = T_c + D_m P_r eta_m / (2 pi) (rotor.py), and C_v is its slope alone. T_c
is reported as evidence (value and interval) for the diagnosis. Over a narrow speed
range an intercept is not determined: T_0 is then the return pressure's torque alone
(T_c = 0, as in the paper) and the fit says which runs would determine it.

The paper neglects the inertial term (quasi-static, j_t_kg_m2 = 0); over the settled
whole cycles used here it drops out of the slope anyway (the sum of omega domega/dt over
a period is zero), and given J_t it also leaves the scatter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from model.identification.estimate import Bounds, Estimate, Fit, IdentificationError, bounded_estimate
from model.identification.records import RunRecord
from model.identification.rotor import Known, balance_columns, return_torque_nm, solve_terms
from model.thinning import thinned
from model.units import rad_s_to_rpm

WIDE_SPEED_RATIO = 1.8
"""Open-circuit speeds spanning at least this max/min ratio determine an intercept."""
COULOMB = "coulomb_torque_nm"


def open_circuit_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "open_circuit" and r.has("p_motor_pa", "speed_rad_s")]


def fit_viscous_friction_open_circuit(
    records: Sequence[RunRecord], *, d_m_m3_rev: float, return_gauge_pa: Known, eta_m: float = 1.0,
    j_t_kg_m2: Known = 0.0, bounds: Bounds | None = None, intercept: bool | None = None,
) -> Fit:
    """C_v (N m s/rad) from open-circuit runs, T_m - J_t domega/dt against omega, with
    the Coulomb torque as evidence where the speed range determines it (intercept None:
    decided by the speed range; True or False forces it).

    figure: speed_rad_s and friction_torque_nm (the fitted points, thinned), the speed
    range in rad/s and rpm, the fitted slope and intercept_nm, constant_torque (the
    Estimate of T_0 the loaded fits use), coulomb_determined and coulomb_reason.
    """
    bounds = bounds or {}
    runs = open_circuit_runs(records)
    if not runs:
        raise IdentificationError(
            "fit_viscous_friction_open_circuit needs open-circuit runs (kind open_circuit, with p_motor_pa and "
            "speed_rad_s); add open-circuit runs at two or more excitations over a wide speed range "
            "(e.g. 0.5 Hz/20 mm and 1 Hz/25 mm)"
        )
    parts = [balance_columns(r, r.settled_balance, d_m_m3_rev=d_m_m3_rev, eta_m=eta_m) for r in runs]
    parts = [p for p in parts if p["speed_rad_s"].size]  # a model-form reading may leave a run no sample
    speed = [s for p in parts for s in (p["speed_rad_s"].min(), p["speed_rad_s"].max())]
    speed_range = (float(min(speed)), float(max(speed)))
    ratio = speed_range[1] / max(speed_range[0], 1e-9)
    fitted = ratio >= WIDE_SPEED_RATIO if intercept is None else intercept
    p_r_torque = _scaled(return_gauge_pa, return_torque_nm(1.0, d_m_m3_rev, eta_m))
    if fitted:
        estimates, x, target = solve_terms(parts, ["c_v_nm_s_rad", "constant_torque_nm"],
                                           {"j_t_kg_m2": j_t_kg_m2}, bounds)
        constant = estimates.pop("constant_torque_nm")
        coulomb = bounded_estimate(COULOMB, constant.value - p_r_torque.value,
                                   _shifted(constant, p_r_torque), "N*m", bounds)
        evidence = {COULOMB: coulomb}
        reason = (f"determined: the open-circuit runs span {ratio:.2f}x in speed "
                  f"({rad_s_to_rpm(speed_range[0]):.0f}-{rad_s_to_rpm(speed_range[1]):.0f} rpm)")
    else:
        estimates, x, target = solve_terms(parts, ["c_v_nm_s_rad"],
                                           {"j_t_kg_m2": j_t_kg_m2, "constant_torque_nm": p_r_torque}, bounds)
        constant = p_r_torque
        evidence = {}
        reason = (f"not determined: the open-circuit runs span {ratio:.2f}x in speed, less than "
                  f"{WIDE_SPEED_RATIO:g}x; add open-circuit runs at a slow and a fast excitation "
                  "(e.g. 0.5 Hz/20 mm and 1 Hz/25 mm; the paper's Fig 6 spans 447-1698 rpm)")
    c_v = estimates["c_v_nm_s_rad"]
    figure = {
        **thinned({"speed_rad_s": x[:, 0], "friction_torque_nm": target}),
        "speed_range_rad_s": speed_range,
        "speed_range_rpm": tuple(rad_s_to_rpm(s) for s in speed_range),
        "slope_nm_s_rad": c_v.value, "intercept_nm": constant.value if fitted else 0.0,
        "constant_torque": constant, "coulomb_determined": fitted, "coulomb_reason": reason,
    }
    return Fit("fit_viscous_friction_open_circuit", {"c_v_nm_s_rad": c_v}, tuple(r.run_id for r in runs), figure,
               evidence)


def _scaled(k: Known, factor: float) -> Estimate:
    if isinstance(k, Estimate):
        return Estimate(k.value * factor, (k.ci95[0] * factor, k.ci95[1] * factor), "N*m")
    return Estimate(float(k) * factor, (float(k) * factor,) * 2, "N*m")


def _shifted(constant: Estimate, p_r_torque: Estimate) -> tuple[float, float]:
    """T_0 - the return pressure's torque, with both intervals (independent fits)."""
    value = constant.value - p_r_torque.value
    half = math.hypot(constant.half_width, p_r_torque.half_width)
    return value - half, value + half
