"""Shaft inertia J_t from the dynamic data (not given in the paper).

The rotor balance (Eq 26) with k_T and C_v known leaves the inertial torque:

    J_t domega/dt = T_m - T_0 - k_T I - C_v omega

J_t is the slope of the right-hand side against the shaft's acceleration (both from
filtered signals, model/differentiate.py), over every sample of every loaded and
open-circuit run away from the filter's edges: the spin-up from rest and the speed
ripple at twice the excitation frequency carry the information. Identifiable whenever
the speed changes; a run held at constant speed says nothing about it. T_0, the
constant torque (rotor.py), comes from the open-circuit fit.
"""

from __future__ import annotations

from collections.abc import Sequence

from model.identification.estimate import Bounds, Fit, IdentificationError
from model.identification.records import RunRecord
from model.identification.rotor import Known, balance_columns, solve_terms
from model.thinning import thinned
from model.vocabulary import SINE_KINDS


def dynamic_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    """Runs of the shock absorber that recorded motor pressure and speed (and current if loaded)."""
    return [r for r in records if r.kind in SINE_KINDS and r.has("p_motor_pa", "speed_rad_s")
            and (r.load_ohm is None or r.has("current_a")) and r.dynamic.any()]


def fit_shaft_inertia(
    records: Sequence[RunRecord], *, k_t: Known, c_v_nm_s_rad: Known, constant_torque_nm: Known,
    d_m_m3_rev: float, eta_m: float = 1.0, bounds: Bounds | None = None,
) -> Fit:
    """J_t (kg m^2): T_m - T_0 - k_T I - C_v omega against domega/dt.

    figure: speed_rate_rad_s2 and inertial_torque_nm (thinned) and the fitted slope.
    """
    runs = dynamic_runs(records)
    if not runs:
        raise IdentificationError(
            "fit_shaft_inertia needs sine or open-circuit runs with p_motor_pa and speed_rad_s; "
            "add sine runs (their spin-up from rest is the most informative part)"
        )
    parts = [balance_columns(r, r.dynamic, d_m_m3_rev=d_m_m3_rev, eta_m=eta_m) for r in runs]
    known = {"k_t": k_t, "c_v_nm_s_rad": c_v_nm_s_rad, "constant_torque_nm": constant_torque_nm}
    estimates, x, torque = solve_terms(parts, ["j_t_kg_m2"], known, bounds or {})
    figure = {**thinned({"speed_rate_rad_s2": x[:, 0], "inertial_torque_nm": torque}),
              "slope_kg_m2": estimates["j_t_kg_m2"].value}
    return Fit("fit_shaft_inertia", estimates, tuple(r.run_id for r in runs), figure)
