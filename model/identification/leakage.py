"""The motor's internal leakage, as the nominal volumetric efficiency of Eqs 18-19,
matched to the measured volumetric efficiency of Fig 18.

The flow the piston drives out (Q_T) does not all turn the motor: some leaks inside it
(Eqs 18-19, K_lk dp), some only compresses the oil in the chambers' large dead volumes
before their outlet valve opens each stroke, some leaks back through closed valves. Only
the first is the motor's; at 40 bar the other two together are more than half of it
(V_ic, V_ir of Table 2 are large), so a plain flow balance would overstate the leakage by
55-65 %. The model holds all three, so eta_v_nominal is chosen such that the model's eta_v (model/etav.py) at each
run's conditions matches the measured one, in the least-squares sense over every loaded
sine run: Gauss-Newton on the one parameter, with the derivative by a finite
difference; eta_v is close to linear in it, so two or three rounds suffice.

The other parameters of the simulation are the ones given, normally the identified
k_V, k_T, R_in, C_v and J_t. Identifiability: any flow loss the model lacks (a cylinder
leak, say) is absorbed into eta_v_nominal; a speed-dependent leakage (the motor_leakage
extension) would need runs at the same pressure and other speeds and is not fitted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from model.etav import (
    flow_runs,
    measured_volumetric_efficiency,
    predicted_volumetric_efficiency,
)
from model.identification.estimate import Estimate, Fit, IdentificationError
from model.identification.records import RunRecord, known
from model.identification.statistics import ci95_from_jacobian
from model.parameters import ParameterSet

STEP = 0.01
"""Finite-difference step in eta_v_nominal."""
TOLERANCE = 1e-4
MAX_ROUNDS = 6


def leakage_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    """Loaded sine runs with a Fig 18 eta_v: open-circuit runs are left out, as their
    line pressure collapses every stroke and their eta_v jitters from cycle to cycle."""
    return [r for r in flow_runs(records) if r.load_ohm and r.amplitude_m and r.accumulator_l]


def fit_leakage_etav(records: Sequence[RunRecord], params: ParameterSet) -> Fit:
    """eta_v_nominal such that the model's Fig 18 eta_v matches the runs'.

    figure: per run run_id, eta_v_measured and eta_v_predicted at the estimate.
    """
    runs = leakage_runs(records)
    if not runs:
        raise IdentificationError(
            "fit_leakage_etav needs loaded sine runs with displacement_m and speed_rad_s and their "
            "frequency_hz, amplitude_m and accumulator_l; add sine runs long enough to settle (10 cycles at 1 Hz)"
        )
    geometry = {"a_cap_m2": params["a_cap_m2"], "a_rod_m2": params["a_rod_m2"], "d_m_m3_rev": params["d_m_m3_rev"]}
    measured = np.array([measured_volumetric_efficiency(r, **geometry).eta_v for r in runs])
    eta = params["eta_v_nominal"]
    for _ in range(MAX_ROUNDS):
        predicted = _predicted(runs, params, eta)
        step = STEP if eta + STEP <= 1.0 else -STEP
        slope = (_predicted(runs, params, eta + step) - predicted) / step
        change = float(slope @ (measured - predicted) / (slope @ slope))
        eta = float(np.clip(eta + change, 0.3, 1.0))
        if abs(change) < TOLERANCE:
            break
    predicted = _predicted(runs, params, eta)
    (ci,) = ci95_from_jacobian([eta], -slope[:, None], [np.array([d]) for d in measured - predicted])
    figure = {"run_id": [r.run_id for r in runs], "eta_v_measured": measured, "eta_v_predicted": predicted}
    return Fit("fit_leakage_etav", {"eta_v_nominal": Estimate(eta, ci, "1")}, tuple(r.run_id for r in runs), figure)


def _predicted(runs: Sequence[RunRecord], params: ParameterSet, eta_v_nominal: float) -> np.ndarray:
    trial = params.with_values({"eta_v_nominal": eta_v_nominal}, origin="fit_leakage_etav trial")
    cache: dict[tuple, float] = {}
    for r in runs:
        key = (r.frequency_hz, r.amplitude_m, r.load_ohm, r.accumulator_l)
        if key not in cache:
            cache[key] = predicted_volumetric_efficiency(
                trial, frequency_hz=known(r.frequency_hz, "frequency_hz", r),
                amplitude_m=known(r.amplitude_m, "amplitude_m", r), load_ohm=r.load_ohm,
                accumulator_l=known(r.accumulator_l, "accumulator_l", r))
    return np.array([cache[(r.frequency_hz, r.amplitude_m, r.load_ohm, r.accumulator_l)] for r in runs])
