"""Online electrical parameters k_V and R_in (Section 4.1, Eqs 29-32, Fig 5a).

The measured shaft speed drives the generator's circuit (Eq 29),

    L_in dI/dt = k_V omega - (R_in + R_L) I - V_d tanh(I/I_d),    U_pre = R_L I   (Eqs 28-30)

and the squared error between measured and predicted load voltage, summed over every
loaded run at every load (Eq 32), is evaluated on a grid over k_V x R_in, then refined
to the continuous optimum by scipy.optimize.least_squares from the grid's best point.

Identifiability: at one load the steady voltage k_V omega R_L / (R_in + R_L) fixes only
the ratio k_V / (R_in + R_L), and the error surface is a valley along that line; each
further load is a valley with another slope, and the optimum is where they cross (the
paper's "intersection point" in Fig 5a). Two distinct loads are needed, four are better.
L_in is not fitted: at 0.5-2 Hz its reactance is under 0.2 % of the circuit's
resistance, so it is taken from the parameter set.

V_d is the rectifier's forward drop (the rectifier_drop mechanism, 0 in the paper). Left
out, a drop goes into k_V and R_in (a constant voltage lost looks, at one speed, like a
lower k_V); so where the loaded runs allow it, at three or more loads or at two loads
with two speeds at one of them, it is fitted beside them and reported as evidence
(value, interval) for the diagnosis. At one speed per load it cannot be told from k_V
and R_in, and the fit says which runs would determine it.

Because U_pre is linear in k_V and V_d, the grid needs two circuit simulations per R_in
and run; the error over (k_V, V_d) is a quadratic in closed form, minimised with V_d >= 0.
Every value stays within its parameter's range (bounded least squares).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import optimize, signal

from model.identification.estimate import Bounds, Fit, IdentificationError, bounded_estimate
from model.identification.records import RunRecord, known
from model.identification.statistics import ci95
from model.thinning import thinned

DEFAULT_K_V_GRID = np.linspace(0.5, 1.5, 201)
DEFAULT_R_IN_GRID_OHM = np.linspace(0.0, 15.0, 151)
COUPLED_LOADED_KINDS = ("sine",)
DROP = "rectifier_drop_v"
DROP_RANGE_V = (0.0, 10.0)
DISTINCT_SPEED = 0.2
"""Two runs at one load count as two speeds if their mean speeds differ by this fraction."""


def predicted_current_a(speed_rad_s: np.ndarray, dt_s: float, k_v: float, r_total_ohm: float, l_in_h: float) -> np.ndarray:
    """Eq 29 driven by a speed series, exact for a speed linear between samples, from
    the steady current of the first sample."""
    lam = r_total_ohm / l_in_h
    decay = math.exp(-lam * dt_s)
    c0 = -math.expm1(-lam * dt_s) / lam
    c1 = (lam * dt_s + math.expm1(-lam * dt_s)) / (lam * lam * dt_s)
    b = np.array([c1, c0 - c1]) * k_v / l_in_h
    a = np.array([1.0, -decay])
    zi = signal.lfilter_zi(b, a) * speed_rad_s[0]
    return signal.lfilter(b, a, speed_rad_s, zi=zi)[0]


def loaded_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    """Loaded runs of the shock absorber that recorded speed and load voltage."""
    return [r for r in records if r.kind in COUPLED_LOADED_KINDS and r.load_ohm and r.has("speed_rad_s", "voltage_v")]


def fit_electrical_grid(
    records: Sequence[RunRecord], *, l_in_h: float,
    k_v_grid: np.ndarray = DEFAULT_K_V_GRID, r_in_grid_ohm: np.ndarray = DEFAULT_R_IN_GRID_OHM,
    bounds: Bounds | None = None, rectifier: bool | None = None, rectifier_current_a: float = 0.05,
) -> Fit:
    """k_V (V s/rad) and R_in (ohm) from every loaded run (Eq 32, Fig 5a), with the
    rectifier drop V_d as evidence where the runs determine it (rectifier None: decided
    by the loads and speeds; True or False forces it).

    figure: k_v_grid, r_in_grid_ohm, surface_v2 (sum of squared errors, V^2, shape
    k_v x r_in, V_d at its best for each pair), valleys (per load: the best k_V at each
    grid R_in), grid_optimum and optimum (k_V, R_in), drop_determined and drop_reason,
    and per run the measured and predicted voltage over time.
    """
    bounds = bounds or {}
    runs = loaded_runs(records)
    loads = sorted({known(r.load_ohm, "load_ohm", r) for r in runs})
    if len(loads) < 2:
        have = f"loads {loads} ohm" if loads else "no loaded sine runs"
        raise IdentificationError(
            f"fit_electrical_grid needs loaded sine runs (speed_rad_s, voltage_v) at two or more loads; "
            f"the archive has {have}: add sine runs at other loads (the paper uses 11, 20, 30 and 40 ohm)"
        )
    determined, reason = drop_determined(runs)
    fitted = determined if rectifier is None else rectifier
    i_d = rectifier_current_a
    sums = np.array([[_sums(r, r_in, l_in_h, i_d) for r_in in r_in_grid_ohm] for r in runs])  # run, r_in, 6
    k = np.asarray(k_v_grid)[:, None]
    total = sums.sum(axis=0)
    drop = _best_drop(k, total) if fitted else np.zeros_like(k * total[None, :, 0])
    surface = _sse(k, drop, total)
    i, j = np.unravel_index(np.argmin(surface), surface.shape)
    x0 = np.array([k_v_grid[i], r_in_grid_ohm[j], drop[i, j]])
    names = ["k_v", "r_in_ohm", DROP][: 3 if fitted else 2]
    lower = [bounds.get("k_v", (1e-6, np.inf))[0], bounds.get("r_in_ohm", (0.0, np.inf))[0], DROP_RANGE_V[0]]
    upper = [bounds.get("k_v", (1e-6, np.inf))[1], bounds.get("r_in_ohm", (0.0, np.inf))[1], DROP_RANGE_V[1]]
    p = len(names)
    start = np.clip(x0[:p], np.array(lower[:p]) + 1e-9, np.array(upper[:p]) - 1e-9)
    result = optimize.least_squares(
        lambda x: np.concatenate(_residuals(runs, *_full(x), l_in_h, i_d)), start,
        jac="3-point", bounds=(lower[:p], upper[:p]), x_scale=np.maximum(np.abs(start), 1.0),
    )
    k_v, r_in, v_d = _full(result.x)
    intervals = ci95(result.x, result.jac, _residuals(runs, k_v, r_in, v_d, l_in_h, i_d))
    units = {"k_v": "V*s/rad", "r_in_ohm": "ohm", DROP: "V"}
    estimates = {n: bounded_estimate(n, float(v), ci, units[n], {**bounds, DROP: DROP_RANGE_V})
                 for n, v, ci in zip(names, result.x, intervals)}
    figure = {
        "k_v_grid": np.asarray(k_v_grid), "r_in_grid_ohm": np.asarray(r_in_grid_ohm), "surface_v2": surface,
        "valleys": {load: _valley(sums[[r.load_ohm == load for r in runs]], v_d) for load in loads},
        "grid_optimum": (float(x0[0]), float(x0[1])), "optimum": (float(k_v), float(r_in)),
        "drop_determined": fitted, "drop_reason": reason if rectifier is None else f"{'fitted' if fitted else 'not fitted'} as asked",
        "runs": {r.run_id: _voltage_trace(r, k_v, r_in, v_d, l_in_h, i_d) for r in runs},
    }
    evidence = {DROP: estimates.pop(DROP)} if fitted else {}
    return Fit("fit_electrical_grid", estimates, tuple(r.run_id for r in runs), figure, evidence)


def drop_determined(runs: Sequence[RunRecord]) -> tuple[bool, str]:
    """Whether the loaded runs can tell a constant drop from k_V and R_in, and why."""
    speeds: dict[float, list[float]] = {}
    for r in runs:
        speeds.setdefault(known(r.load_ohm, "load_ohm", r), []).append(float(np.mean(r.channels["speed_rad_s"][r.settled])))
    two_speeds = [load for load, w in speeds.items() if max(w) > (1 + DISTINCT_SPEED) * min(w)]
    if len(speeds) >= 3 or (len(speeds) >= 2 and two_speeds):
        how = f"{len(speeds)} loads" if len(speeds) >= 3 else f"two loads, two speeds at {two_speeds[0]:g} ohm"
        return True, f"determined: the loaded runs have {how}"
    return False, ("not determined: the loaded runs have two loads at one speed each; add sine runs at a third "
                   "load or at another excitation (e.g. 0.5 Hz/25 mm and 1 Hz/25 mm at 11, 20, 30 and 40 ohm, "
                   "as the paper's Fig 5a)")


def _full(x: np.ndarray) -> tuple[float, float, float]:
    return float(x[0]), float(x[1]), float(x[2]) if len(x) > 2 else 0.0


def _unit_voltages(r: RunRecord, r_in: float, l_in_h: float, i_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Predicted voltage per unit k_V and per unit V_d (driven by tanh(I/I_d) of the
    measured current), over the whole run."""
    dt = 1.0 / r.sample_rate_hz
    load_ohm = known(r.load_ohm, "load_ohm", r)
    r_total = r_in + load_ohm
    per_k_v = predicted_current_a(r.channels["speed_rad_s"], dt, 1.0, r_total, l_in_h)
    per_drop = -predicted_current_a(np.tanh(r.channels["current_a"] / i_d), dt, 1.0, r_total, l_in_h) \
        if "current_a" in r.channels else np.zeros_like(per_k_v)
    return load_ohm * per_k_v, load_ohm * per_drop


def _sums(r: RunRecord, r_in: float, l_in_h: float, i_d: float) -> tuple[float, ...]:
    u = r.channels["voltage_v"][r.dynamic]
    b, c = (v[r.dynamic] for v in _unit_voltages(r, r_in, l_in_h, i_d))
    return float(u @ u), float(u @ b), float(b @ b), float(u @ c), float(b @ c), float(c @ c)


def _sse(k: np.ndarray, d: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Eq 32: sum (U - k b - d c)^2 in closed form, over k x r_in (s: sums per r_in)."""
    uu, ub, bb, uc, bc, cc = (s[None, :, n] for n in range(6))
    return uu - 2 * k * ub - 2 * d * uc + k * k * bb + 2 * k * d * bc + d * d * cc


def _best_drop(k: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The V_d >= 0 that minimises Eq 32 at each (k_V, R_in)."""
    cc = np.maximum(s[None, :, 5], np.finfo(float).tiny)
    return np.clip((s[None, :, 3] - k * s[None, :, 4]) / cc, *DROP_RANGE_V)


def _valley(sums: np.ndarray, v_d: float) -> np.ndarray:
    """Best k_V at each R_in for the runs at one load, at the fitted drop."""
    total = sums.sum(axis=0)
    return (total[:, 1] - v_d * total[:, 4]) / total[:, 2]


def _residuals(runs: Sequence[RunRecord], k_v: float, r_in: float, v_d: float, l_in_h: float,
               i_d: float) -> list[np.ndarray]:
    out = []
    for r in runs:
        b, c = _unit_voltages(r, r_in, l_in_h, i_d)
        out.append((r.channels["voltage_v"] - k_v * b - v_d * c)[r.dynamic])
    return out


def _voltage_trace(r: RunRecord, k_v: float, r_in: float, v_d: float, l_in_h: float, i_d: float) -> dict[str, np.ndarray]:
    b, c = _unit_voltages(r, r_in, l_in_h, i_d)
    return thinned({"time_s": r.time_s, "voltage_v": r.channels["voltage_v"], "voltage_predicted_v": k_v * b + v_d * c})
