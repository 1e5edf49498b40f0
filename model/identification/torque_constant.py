"""Torque constant k_T online (Section 4.1, Eq 38, Fig 5b).

The effective motor torque, what is left of the motor's torque (Eq 24, from the measured
pressure) after friction and the shaft's acceleration, is the generator's load torque:

    T_eff = T_m - T_c - C_v omega - J_t domega/dt = k_T I             (Eq 38)

k_T is the slope of T_eff against the measured current over the settled whole cycles of
every loaded run. The constant torque T_0 = T_c + D_m P_r eta_m / (2 pi) (rotor.py)
comes from the open-circuit fit. Identifiable given C_v (from open-circuit runs): on
loaded runs alone C_v omega and k_T I are nearly collinear, since I follows omega
(Eq 29). Over whole settled cycles the inertial term nearly drops out of the slope.
"""

from __future__ import annotations

from collections.abc import Sequence

from model.identification.estimate import Bounds, Fit, IdentificationError
from model.identification.records import RunRecord
from model.identification.rotor import Known, balance_columns, solve_terms
from model.thinning import thinned


def loaded_torque_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "sine" and r.load_ohm and r.has("p_motor_pa", "speed_rad_s", "current_a")]


def fit_torque_constant(
    records: Sequence[RunRecord], *, c_v_nm_s_rad: Known, j_t_kg_m2: Known, constant_torque_nm: Known,
    d_m_m3_rev: float, eta_m: float = 1.0, bounds: Bounds | None = None,
) -> Fit:
    """k_T (N m/A) from loaded runs: T_m - T_0 - C_v omega - J_t domega/dt against I.

    figure: current_a and effective_torque_nm (thinned) and the fitted slope.
    """
    runs = loaded_torque_runs(records)
    if not runs:
        raise IdentificationError(
            "fit_torque_constant needs loaded sine runs with p_motor_pa, speed_rad_s and current_a; "
            "add sine runs with a load (e.g. 1 Hz/25 mm at 20 ohm)"
        )
    parts = [balance_columns(r, r.settled_balance, d_m_m3_rev=d_m_m3_rev, eta_m=eta_m) for r in runs]
    parts = [p for p in parts if p["speed_rad_s"].size]  # a model-form reading may leave a run no sample
    known = {"c_v_nm_s_rad": c_v_nm_s_rad, "j_t_kg_m2": j_t_kg_m2, "constant_torque_nm": constant_torque_nm}
    estimates, x, torque = solve_terms(parts, ["k_t"], known, bounds or {})
    figure = {**thinned({"current_a": x[:, 0], "effective_torque_nm": torque}), "slope_nm_a": estimates["k_t"].value}
    return Fit("fit_torque_constant", estimates, tuple(r.run_id for r in runs), figure)
