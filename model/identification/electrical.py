"""Online electrical parameters k_V and R_in (Section 4.1, Eqs 29-32, Fig 5a).

The measured shaft speed drives the generator's circuit (Eq 29),

    L_in dI/dt = k_V omega - (R_in + R_L) I,    U_pre = R_L I          (Eqs 28-30)

and the squared error between measured and predicted load voltage, summed over every
loaded run at every load (Eq 32), is evaluated on a grid over k_V x R_in, then refined
to the continuous optimum by scipy.optimize.least_squares from the grid's best point.

Identifiability: at one load the steady voltage k_V omega R_L / (R_in + R_L) fixes only
the ratio k_V / (R_in + R_L), and the error surface is a valley along that line; each
further load is a valley with another slope, and the optimum is where they cross (the
paper's "intersection point" in Fig 5a). Two distinct loads are needed, four are better.
L_in is not fitted: at 0.5-2 Hz its reactance is under 0.2 % of the circuit's
resistance, so it is taken from the parameter set.

Because U_pre is proportional to k_V, the grid needs one circuit simulation per R_in and
run; the error along k_V is a quadratic in closed form.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import optimize, signal

from model.identification.estimate import Estimate, Fit, IdentificationError
from model.identification.records import RunRecord
from model.identification.statistics import ci95_from_jacobian
from model.thinning import thinned

DEFAULT_K_V_GRID = np.linspace(0.5, 1.5, 201)
DEFAULT_R_IN_GRID_OHM = np.linspace(0.0, 15.0, 151)
COUPLED_LOADED_KINDS = ("sine",)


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
) -> Fit:
    """k_V (V s/rad) and R_in (ohm) from every loaded run (Eq 32, Fig 5a).

    figure: k_v_grid, r_in_grid_ohm, surface_v2 (sum of squared errors, V^2, shape
    k_v x r_in), valleys (per load: the best k_V at each grid R_in), grid_optimum and
    optimum (k_V, R_in), and per run the measured and predicted voltage over time.
    """
    runs = loaded_runs(records)
    loads = sorted({r.load_ohm for r in runs})
    if len(loads) < 2:
        have = f"loads {loads} ohm" if loads else "no loaded sine runs"
        raise IdentificationError(
            f"fit_electrical_grid needs loaded sine runs (speed_rad_s, voltage_v) at two or more loads; "
            f"the archive has {have}: add sine runs at other loads (the paper uses 11, 20, 30 and 40 ohm)"
        )
    sums = np.array([[_sums(r, r_in, l_in_h) for r_in in r_in_grid_ohm] for r in runs])  # run, r_in, (uu, ub, bb)
    k = np.asarray(k_v_grid)[:, None]
    surface = sum(_sse(k, s) for s in sums)
    i, j = np.unravel_index(np.argmin(surface), surface.shape)
    x0 = np.array([k_v_grid[i], r_in_grid_ohm[j]])
    result = optimize.least_squares(
        lambda x: np.concatenate(_residuals(runs, x[0], x[1], l_in_h)), x0,
        jac="3-point", bounds=([1e-6, 0.0], [np.inf, np.inf]), x_scale=np.maximum(np.abs(x0), 1.0),
    )
    k_v, r_in = result.x
    blocks = _residuals(runs, k_v, r_in, l_in_h)
    (ci_k, ci_r) = ci95_from_jacobian(result.x, result.jac, blocks)
    figure = {
        "k_v_grid": np.asarray(k_v_grid), "r_in_grid_ohm": np.asarray(r_in_grid_ohm), "surface_v2": surface,
        "valleys": {load: _valley(sums[[r.load_ohm == load for r in runs]]) for load in loads},
        "grid_optimum": (float(x0[0]), float(x0[1])), "optimum": (float(k_v), float(r_in)),
        "runs": {r.run_id: _voltage_trace(r, k_v, r_in, l_in_h) for r in runs},
    }
    return Fit(
        "fit_electrical_grid",
        {"k_v": Estimate(float(k_v), ci_k, "V*s/rad"), "r_in_ohm": Estimate(float(r_in), ci_r, "ohm")},
        tuple(r.run_id for r in runs), figure,
    )


def _unit_voltage(r: RunRecord, r_in: float, l_in_h: float) -> np.ndarray:
    """Predicted voltage per unit k_V, on the run's dynamic samples."""
    dt = 1.0 / r.sample_rate_hz
    current = predicted_current_a(r.channels["speed_rad_s"], dt, 1.0, r_in + r.load_ohm, l_in_h)
    return r.load_ohm * current[r.dynamic]


def _sums(r: RunRecord, r_in: float, l_in_h: float) -> tuple[float, float, float]:
    u = r.channels["voltage_v"][r.dynamic]
    b = _unit_voltage(r, r_in, l_in_h)
    return float(u @ u), float(u @ b), float(b @ b)


def _sse(k: np.ndarray, sums: np.ndarray) -> np.ndarray:
    """Eq 32 for one run: sum (U - k b)^2 = uu - 2 k ub + k^2 bb, over k x r_in."""
    return sums[None, :, 0] - 2 * k * sums[None, :, 1] + k * k * sums[None, :, 2]


def _valley(sums: np.ndarray) -> np.ndarray:
    """Best k_V at each R_in for the runs at one load."""
    total = sums.sum(axis=0)
    return total[:, 1] / total[:, 2]


def _residuals(runs: Sequence[RunRecord], k_v: float, r_in: float, l_in_h: float) -> list[np.ndarray]:
    return [r.channels["voltage_v"][r.dynamic] - k_v * _unit_voltage(r, r_in, l_in_h) for r in runs]


def _voltage_trace(r: RunRecord, k_v: float, r_in: float, l_in_h: float) -> dict[str, np.ndarray]:
    predicted = r.load_ohm * predicted_current_a(r.channels["speed_rad_s"], 1.0 / r.sample_rate_hz, k_v, r_in + r.load_ohm, l_in_h)
    return thinned({"time_s": r.time_s, "voltage_v": r.channels["voltage_v"], "voltage_predicted_v": predicted})
