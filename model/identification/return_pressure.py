"""The tank (return) pressure P_r from the chamber pressures (not given in the paper).

Each chamber refills from the tank through its inlet check valve and delivers into the
line through its outlet valve (Eqs 8-9: Q = C_d A_cv sqrt(2 (dp - P_cv) / rho) above the
preload P_cv). Away from the stroke's ends the chamber's flow is the piston's, Q = A |v|
(A_cap or A_rod; the oil's compression is a fraction of a per cent there), so

    refilling:   P_r - p_chamber  = P_cv + a Q^2                 (inlet valve open)
    delivering:  p_chamber - p_line = P_cv + a Q^2               (outlet valve open)

with a = rho / (2 (C_d A_cv)^2). Both chambers, both valves of a kind: one linear least
squares in (P_r, P_cv, a) over every run, p_cap_pa and p_rod_pa against p_acc_pa (the
line at the accumulator port), gauge. The delivering rows fix P_cv and a, the refilling
rows then P_r; refilling alone would fix only P_r - P_cv.

Samples used: the run's dynamic samples where the piston moves at 30 % of its peak speed
or more (away from the reversals, where the chamber's oil decompresses or compresses),
a refilling chamber below the line by 2 bar and not cavitating (absolute pressure above
MIN_ABSOLUTE_PA: a cavitating chamber draws less than A |v|), a delivering one within
MAX_DELIVERY_DROP_PA above the line. Rows whose residual is an outlier (beyond 5 robust
standard deviations) are dropped, twice, as the selection's edges (a valve cracking) do
not follow the law.

Identifiability: the refilling chamber must not cavitate at the speeds recorded. With an
open tank (P_r = 0 gauge) the 0.7 bar preload leaves 0.3 bar, so a fast run (1 Hz/25 mm)
cavitates through most of its refill and only the slower parts of the stroke count;
0.5 Hz runs refill without cavitating.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from model.identification.estimate import Bounds, Fit, IdentificationError, bounded_estimate
from model.identification.records import RunRecord
from model.identification.statistics import bounded_lstsq, ci95
from model.thinning import thinned

CHANNELS = ("p_cap_pa", "p_rod_pa", "p_acc_pa", "velocity_m_s")
ATMOSPHERE_PA = 101325.0
MIN_ABSOLUTE_PA = 0.25e5
MIN_SPEED_FRACTION = 0.3
MAX_DELIVERY_DROP_PA = 5.0e5
MIN_REFILL_BELOW_LINE_PA = 2.0e5
MIN_ROWS = 50
OUTLIER_SIGMAS = 5.0


def refill_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind in ("sine", "open_circuit") and r.has(*CHANNELS) and r.dynamic.any()]


def fit_return_pressure_refill(
    records: Sequence[RunRecord], *, a_cap_m2: float, a_rod_m2: float, bounds: Bounds | None = None,
) -> Fit:
    """return_gauge_pa (Pa) from the refilling and delivering chambers, with the valves'
    preload P_cv (p_cv_pa) as evidence.

    figure: refill flow_m3_s and chamber_pa (thinned, refilling rows), the fitted
    drop coefficient valve_pa_s2_m6, and rows (refilling, delivering) used.
    """
    bounds = bounds or {}
    runs = refill_runs(records)
    used = [(r, b) for r, b in ((r, _rows(r, a_cap_m2, a_rod_m2)) for r in runs) if b[1].size]
    x = np.concatenate([np.zeros((0, 3)), *(b[0] for _, b in used)])
    y = np.concatenate([np.zeros(0), *(b[1] for _, b in used)])
    run_of = np.concatenate([np.zeros(0, int), *(np.full(b[1].size, i) for i, (_, b) in enumerate(used))])
    keep = np.ones(y.size, bool)
    lower = [bounds.get("return_gauge_pa", (0.0, np.inf))[0], 0.0, 0.0]
    upper = [bounds.get("return_gauge_pa", (0.0, np.inf))[1], np.inf, np.inf]
    for _ in range(3 if y.size else 0):
        values = bounded_lstsq(x[keep], y[keep], (lower, upper))
        residuals = y - x @ values
        sigma = 1.4826 * np.median(np.abs(residuals[keep] - np.median(residuals[keep])))
        keep = np.abs(residuals) <= OUTLIER_SIGMAS * max(sigma, 1.0)
    refills, deliveries = int(np.sum(keep & (x[:, 0] > 0))), int(np.sum(keep & (x[:, 0] == 0)))
    if refills < MIN_ROWS or deliveries < MIN_ROWS:
        raise IdentificationError(
            "fit_return_pressure_refill needs sine or open-circuit runs recording p_cap_pa, p_rod_pa, p_acc_pa and "
            f"displacement_m in which a chamber refills without cavitating; the archive has {refills} refilling and "
            f"{deliveries} delivering samples that follow the valve law: add slow sine runs (e.g. 0.5 Hz/25 mm at "
            "40 ohm), in which the refilling chamber stays above vacuum"
        )
    values = bounded_lstsq(x[keep], y[keep], (lower, upper))
    residuals = y - x @ values
    order = np.argsort(run_of[keep], kind="stable")
    kept_runs = run_of[keep][order]
    splits = np.flatnonzero(np.diff(kept_runs)) + 1
    intervals = ci95(values, -x[keep][order], np.split(residuals[keep][order], splits))
    p_r = bounded_estimate("return_gauge_pa", float(values[0]), intervals[0], "Pa", bounds)
    p_cv = bounded_estimate("p_cv_pa", float(values[1]), intervals[1], "Pa", bounds)
    refill = keep & (x[:, 0] > 0)
    figure = {
        **thinned({"flow_m3_s": np.sqrt(-x[refill, 2]), "chamber_pa": y[refill]}),
        "valve_pa_s2_m6": float(values[2]), "rows": (int(refill.sum()), int((keep & (x[:, 0] == 0)).sum())),
    }
    return Fit("fit_return_pressure_refill", {"return_gauge_pa": p_r}, tuple(r.run_id for r, _ in used), figure,
               {"p_cv_pa": p_cv})


def _rows(r: RunRecord, a_cap_m2: float, a_rod_m2: float) -> tuple[np.ndarray, np.ndarray]:
    """Design rows [P_r, P_cv, a] and targets of one run: refilling rows p = P_r - P_cv - a Q^2,
    delivering rows p - p_line = P_cv + a Q^2."""
    ch = r.channels
    v = ch["velocity_m_s"]
    line = ch["p_acc_pa"]
    fast = r.dynamic & (np.abs(v) >= MIN_SPEED_FRACTION * np.max(np.abs(v[r.dynamic])))
    rows, targets = [], []
    for p, area, expanding in ((ch["p_cap_pa"], a_cap_m2, v < 0), (ch["p_rod_pa"], a_rod_m2, v > 0)):
        q2 = (area * v) ** 2
        refill = fast & expanding & (p + ATMOSPHERE_PA > MIN_ABSOLUTE_PA) & (p < line - MIN_REFILL_BELOW_LINE_PA)
        deliver = fast & ~expanding & (p - line > 0.0) & (p - line < MAX_DELIVERY_DROP_PA)
        rows += [np.column_stack([np.ones(refill.sum()), -np.ones(refill.sum()), -q2[refill]]),
                 np.column_stack([np.zeros(deliver.sum()), np.ones(deliver.sum()), q2[deliver]])]
        targets += [p[refill], (p - line)[deliver]]
    return np.concatenate(rows), np.concatenate(targets)
