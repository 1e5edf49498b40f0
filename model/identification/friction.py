"""Viscous friction C_v from open-circuit runs (Section 4.1, Eqs 33-37, Fig 6).

With the circuit open (I = 0) the motor's torque only turns the shaft against friction:

    T_m - J_t domega/dt = T_rf = C_v omega                            (Eqs 35-37)

T_m from the measured motor pressure (Eq 24), against the measured speed: a line through
the origin whose slope is C_v, which lumps the motor's internal viscous drag with the
bearings' (Eq 34). The paper neglects the inertial term (quasi-static, j_t_kg_m2 = 0);
over the settled whole cycles used here it drops out of the slope anyway (the sum of
omega domega/dt over a period is zero), and given J_t it also leaves the scatter.
Identifiable from open-circuit runs alone; two or more excitations widen the speed range.
"""

from __future__ import annotations

from collections.abc import Sequence

from model.identification.estimate import Fit, IdentificationError
from model.identification.records import RunRecord
from model.identification.rotor import Known, balance_columns, solve_term
from model.thinning import thinned
from model.units import rad_s_to_rpm


def open_circuit_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "open_circuit" and r.has("p_motor_pa", "speed_rad_s")]


def fit_viscous_friction_open_circuit(
    records: Sequence[RunRecord], *, d_m_m3_rev: float, return_gauge_pa: float, eta_m: float = 1.0,
    j_t_kg_m2: Known = 0.0,
) -> Fit:
    """C_v (N m s/rad) from open-circuit runs, T_m - J_t domega/dt against omega.

    figure: speed_rad_s and friction_torque_nm (the fitted points, thinned), the speed
    range in rad/s and rpm, and the fitted slope.
    """
    runs = open_circuit_runs(records)
    if not runs:
        raise IdentificationError(
            "fit_viscous_friction_open_circuit needs open-circuit runs (kind open_circuit, with p_motor_pa and "
            "speed_rad_s); add open-circuit runs at two or more excitations (e.g. 1 Hz/20 mm and 1 Hz/25 mm)"
        )
    parts = [balance_columns(r, r.settled, d_m_m3_rev=d_m_m3_rev, return_gauge_pa=return_gauge_pa, eta_m=eta_m)
             for r in runs]
    estimate, speed, torque = solve_term(parts, "c_v_nm_s_rad", {"j_t_kg_m2": j_t_kg_m2})
    speed_range = (float(speed.min()), float(speed.max()))
    figure = {
        **thinned({"speed_rad_s": speed, "friction_torque_nm": torque}),
        "speed_range_rad_s": speed_range,
        "speed_range_rpm": tuple(rad_s_to_rpm(s) for s in speed_range),
        "slope_nm_s_rad": estimate.value,
    }
    return Fit("fit_viscous_friction_open_circuit", {"c_v_nm_s_rad": estimate}, tuple(r.run_id for r in runs), figure)
