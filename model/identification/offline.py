"""The generator alone on a drive motor (Section 4.1, Figs 7-8): k_V and k_T offline.

At an imposed, constant speed the current is steady (dI/dt = 0 in Eq 29), so the mean
voltage and current of each run satisfy

    U = k_V omega R_L / (R_in + R_L)   <=>   U = k_V omega - R_in I          (Fig 8a)
    T = k_T I + C_gen omega                                                  (Fig 8b)

with T the torque the drive measures: the generator's electromagnetic torque plus its
own viscous drag (C_gen, which in the coupled rig is part of C_v). Both are linear
least squares over the runs' means, one point per run. Identifiability: at one load I
is proportional to omega, so k_V cannot be told from R_in, nor k_T from C_gen: two or
more loads are needed, and at least three runs, e.g. two speeds at each of two loads.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from model.identification.estimate import Estimate, Fit, IdentificationError
from model.identification.records import RunRecord
from model.identification.statistics import linear_fit

CHANNELS = ("speed_rad_s", "voltage_v", "current_a", "torque_nm")


def offline_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "offline_generator" and r.load_ohm and r.has(*CHANNELS)]


def fit_offline_generator(records: Sequence[RunRecord]) -> Fit:
    """k_V, R_in, k_T and C_gen from the offline runs' mean voltage, current and torque.

    figure: per run load_ohm, speed_rad_s, voltage_v, current_a, torque_nm (means).
    """
    runs = offline_runs(records)
    loads = {r.load_ohm for r in runs}
    if len(loads) < 2 or len(runs) < 3:
        raise IdentificationError(
            "fit_offline_generator needs offline_generator runs (speed, voltage, current, torque) at two or more "
            f"loads, three runs at least; the archive has {len(runs)} at loads {sorted(loads)} ohm: add offline "
            "runs at two or more speeds for each of two loads (the paper: 150-900 rpm at 11, 20, 30, 40 ohm)"
        )
    means = {name: np.array([r.mean(r.channels[name]) for r in runs]) for name in CHANNELS}
    one_point_each = [slice(i, i + 1) for i in range(len(runs))]
    w, u, i, t = (means[name] for name in CHANNELS)
    (k_v, minus_r_in), (ci_kv, ci_r), _ = linear_fit([w, i], u, one_point_each)
    (k_t, c_gen), (ci_kt, ci_c), _ = linear_fit([i, w], t, one_point_each)
    estimates = {
        "k_v": Estimate(float(k_v), ci_kv, "V*s/rad"),
        "r_in_ohm": Estimate(float(-minus_r_in), (-ci_r[1], -ci_r[0]), "ohm"),
        "k_t": Estimate(float(k_t), ci_kt, "N*m/A"),
        "c_gen_nm_s_rad": Estimate(float(c_gen), ci_c, "N*m*s/rad"),
    }
    figure = {"load_ohm": np.array([r.load_ohm for r in runs]), **means}
    return Fit("fit_offline_generator", estimates, tuple(r.run_id for r in runs), figure)
