"""The generator alone on a drive motor (Section 4.1, Figs 7-8): k_V and k_T offline.

At an imposed, constant speed the current is steady (dI/dt = 0 in Eq 29), so the mean
voltage and current of each run satisfy

    U = k_V omega R_L / (R_in + R_L)   <=>   U = k_V omega - R_in I - V_d    (Fig 8a)
    T = k_T I + C_gen omega                                                  (Fig 8b)

with T the torque the drive measures: the generator's electromagnetic torque plus its
own viscous drag (C_gen, which in the coupled rig is part of C_v). Both are linear
least squares over the runs' means, one point per run. Identifiability: at one load I
is proportional to omega, so k_V cannot be told from R_in, nor k_T from C_gen: two or
more loads are needed, and at least three runs, e.g. two speeds at each of two loads.
V_d, the rectifier's forward drop (0 in the paper), is fitted as the voltage line's
intercept where the runs allow it (MIN_RUNS_FOR_DROP runs, two speeds at each of two
loads: the paper's 6 speeds x 4 loads do) and reported as evidence; otherwise it is 0,
and a drop would bias k_V and R_in. Every value stays within its parameter's range
(C_gen >= 0: bounded least squares); an estimate on a bound says so.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from model.identification.estimate import Bounds, Fit, IdentificationError, bounded_estimate
from model.identification.records import RunRecord, known
from model.identification.statistics import linear_fit

CHANNELS = ("speed_rad_s", "voltage_v", "current_a", "torque_nm")
MIN_RUNS_FOR_DROP = 6
DROP_RANGE_V = (0.0, 10.0)


def offline_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "offline_generator" and r.load_ohm and r.has(*CHANNELS)]


def fit_offline_generator(records: Sequence[RunRecord], bounds: Bounds | None = None) -> Fit:
    """k_V, R_in, k_T and C_gen from the offline runs' mean voltage, current and torque,
    with the rectifier drop as evidence where the runs determine it.

    figure: per run load_ohm, speed_rad_s, voltage_v, current_a, torque_nm (means),
    drop_determined and drop_reason.
    """
    bounds = {**(bounds or {}), "rectifier_drop_v": DROP_RANGE_V}
    runs = offline_runs(records)
    loads = {known(r.load_ohm, "load_ohm", r) for r in runs}
    if len(loads) < 2 or len(runs) < 3:
        raise IdentificationError(
            "fit_offline_generator needs offline_generator runs (speed, voltage, current, torque) at two or more "
            f"loads, three runs at least; the archive has {len(runs)} at loads {sorted(loads)} ohm: add offline "
            "runs at two or more speeds for each of two loads (the paper: 150-900 rpm at 11, 20, 30, 40 ohm)"
        )
    means = {name: np.array([r.mean(r.channels[name]) for r in runs]) for name in CHANNELS}
    one_point_each = [slice(i, i + 1) for i in range(len(runs))]
    w, u, i, t = (means[name] for name in CHANNELS)
    determined, reason = _drop_determined(runs)
    names = ["k_v", "r_in_ohm", "rectifier_drop_v"][: 3 if determined else 2]
    lower, upper = zip(*(_range(n, bounds) for n in names))
    columns = [w, -i, -np.ones_like(w)][: len(names)]
    voltage, voltage_ci, _ = linear_fit(columns, u, one_point_each, (lower, upper))
    lower, upper = zip(*(_range(n, bounds) for n in ("k_t", "c_gen_nm_s_rad")))
    torque, torque_ci, _ = linear_fit([i, w], t, one_point_each, (lower, upper))
    units = {"k_v": "V*s/rad", "r_in_ohm": "ohm", "rectifier_drop_v": "V", "k_t": "N*m/A", "c_gen_nm_s_rad": "N*m*s/rad"}
    estimates = {n: bounded_estimate(n, float(v), ci, units[n], bounds)
                 for n, v, ci in zip([*names, "k_t", "c_gen_nm_s_rad"], [*voltage, *torque], [*voltage_ci, *torque_ci])}
    evidence = {"rectifier_drop_v": estimates.pop("rectifier_drop_v")} if determined else {}
    figure = {"load_ohm": np.array([r.load_ohm for r in runs]), **means, "drop_determined": determined,
              "drop_reason": reason}
    return Fit("fit_offline_generator", estimates, tuple(r.run_id for r in runs), figure, evidence)


def _range(name: str, bounds: Bounds) -> tuple[float, float]:
    return bounds.get(name, (-np.inf, np.inf))


def _drop_determined(runs: Sequence[RunRecord]) -> tuple[bool, str]:
    speeds: dict[float, set[float]] = {}
    for r in runs:
        speeds.setdefault(known(r.load_ohm, "load_ohm", r), set()).add(round(r.mean(r.channels["speed_rad_s"]), 1))
    loads_with_two = [load for load, w in speeds.items() if len(w) >= 2]
    if len(runs) >= MIN_RUNS_FOR_DROP and len(loads_with_two) >= 2:
        return True, f"determined: {len(runs)} offline runs, two or more speeds at {len(loads_with_two)} loads"
    return False, (f"not determined: {len(runs)} offline runs; add offline runs to {MIN_RUNS_FOR_DROP} or more, "
                   "two or more speeds at each of two loads (the paper: 150-900 rpm at 11, 20, 30, 40 ohm)")
