"""The tank (return) pressure P_r from the chamber pressures (not given in the paper).

At rest with the line vented the whole circuit sits at the tank pressure: the line
drains to the tank through the motor, and the chambers, between the line and the tank
behind their check valves, follow it once the valves' leakage has evened out the
preloads. A run's rest window (recorded before its motion by `regen run`, rest_s; its
reading: each channel's mean, `rest_reading`, passed by run id whether or not the run's
record window is usable) or, failing one, the first sample of a run recorded from rest
(RunRecord.start) then reads P_r on every pressure transducer. Such a reading
counts where the shaft is still and all four transducers (p_cap, p_rod, p_acc, p_motor)
agree within REST_SPREAD_PA. Where the line is still pressurised (p_acc or p_motor more
than REST_SPREAD_PA above the chambers: the accumulator holding its charge since the last
run) the outlet valves hold the line off the chambers, which may sit anywhere between
the tank pressure less the refill preload and the line: such a window does not read P_r,
and the fit says so and brackets P_r as below.

In motion each chamber refills from the tank through its inlet check valve and delivers
into the line through its outlet valve (Eqs 8-9: Q = C_d A_cv sqrt(2 (dp - P_cv) / rho)
above the preload). Away from the stroke's ends the chamber's flow is the piston's,
Q = A |v| (A_cap or A_rod; the oil's compression is a fraction of a per cent there), so

    refilling:   p_chamber = (P_r - P_cv,refill) - a Q^2            (inlet valve open)
    delivering:  p_chamber - p_line = P_cv + a Q^2                  (outlet valve open)

with a = rho / (2 (C_d A_cv)^2), one valve type. Both chambers: one linear least squares
in (P_r - P_cv,refill, P_cv, a) over every run, p_cap_pa and p_rod_pa against p_acc_pa
(the line at the accumulator port), gauge. The refilling rows fix only the difference
P_r - P_cv,refill: the refill valves' preload is evidence where a reading at rest gives
P_r. Without one P_r is bracketed, between that difference (a refill valve without
preload) and the difference plus the outlet valves' preload (the same valve type), and
reported as not determined.

Samples used: the run's dynamic samples where the piston moves at 30 % of its peak speed
or more (away from the reversals, where the chamber's oil decompresses or compresses),
a refilling chamber below the line by 2 bar and not cavitating (absolute pressure above
MIN_ABSOLUTE_PA: a cavitating chamber draws less than A |v|), a delivering one within
MAX_DELIVERY_DROP_PA above the line. Rows whose residual is an outlier (beyond 5 robust
standard deviations) are dropped, twice, as the selection's edges (a valve cracking) do
not follow the law.

Identifiability: the refilling chamber must not cavitate at the speeds recorded. With an
open tank (P_r = 0 gauge) a 0.7 bar refill preload leaves 0.3 bar, so a fast run
(1 Hz/25 mm) cavitates through most of its refill and only the slower parts of the
stroke count; 0.5 Hz runs refill without cavitating.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

from model.identification.estimate import Bounds, Estimate, Fit, IdentificationError, bounded_estimate
from model.identification.records import RunRecord
from model.identification.statistics import bounded_lstsq, ci95
from model.thinning import thinned
from model.vocabulary import SINE_KINDS

CHANNELS = ("p_cap_pa", "p_rod_pa", "p_acc_pa", "velocity_m_s")
CHAMBERS = ("p_cap_pa", "p_rod_pa")
LINE = ("p_acc_pa", "p_motor_pa")
PRESSURES = (*CHAMBERS, *LINE)
RestReadings = Mapping[str, Mapping[str, float]]
"""Each run's reading at rest (its rest window's channel means), by run id."""
RECORD_REST = "record a rest window before the motion (rest_s in the campaign, docs/campaign.md) with the line vented"
REST_SPEED_RAD_S = 1.0
REST_SPREAD_PA = 0.2e5
REST_RESOLUTION_PA = 0.02e5
"""Floor of the rest reading's half-interval: a few ADC counts of a 250 bar transducer."""
ATMOSPHERE_PA = 101325.0
MIN_ABSOLUTE_PA = 0.25e5
MIN_SPEED_FRACTION = 0.3
MAX_DELIVERY_DROP_PA = 5.0e5
MIN_REFILL_BELOW_LINE_PA = 2.0e5
MIN_ROWS = 50
OUTLIER_SIGMAS = 5.0


def refill_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind in SINE_KINDS and r.has(*CHANNELS) and r.dynamic.any()]


def rest_reading(channels: Mapping[str, np.ndarray]) -> dict[str, float]:
    """A rest window's reading: each channel's mean over its finite samples (a channel
    without one is left out)."""
    reading = {}
    for name, values in channels.items():
        finite = np.asarray(values, float)[np.isfinite(values)]
        if finite.size:
            reading[name] = float(finite.mean())
    return reading


def fit_return_pressure_refill(
    records: Sequence[RunRecord], *, a_cap_m2: float, a_rod_m2: float, bounds: Bounds | None = None,
    rest: RestReadings | None = None,
) -> Fit:
    """return_gauge_pa (Pa) from readings at rest (`rest`: rest windows by run id; else
    the first samples of runs recorded from rest) and from the refilling and delivering
    chambers, with the valves' preloads (p_cv_pa, p_cv_refill_pa) as evidence.

    figure: refill flow_m3_s and chamber_pa (thinned, refilling rows), the fitted
    drop coefficient valve_pa_s2_m6, rows (refilling, delivering) used, rest_readings,
    pressurised_at_rest (runs whose rest reading found the line pressurised), determined
    and detail (a sentence: how, or which runs would determine it).
    """
    bounds = bounds or {}
    at_rest, pressurised = _rest({**{r.run_id: r.start for r in records}, **(rest or {})}, bounds)
    valves = _valve_fit(records, a_cap_m2, a_rod_m2)
    if at_rest is None and isinstance(valves, str):
        raise IdentificationError(valves + _pressurised_note(pressurised) + f"; or {RECORD_REST}, "
                                  "which reads the tank pressure")
    evidence: dict[str, Estimate] = {}
    figure: dict = {"rest_readings": 0 if at_rest is None else at_rest[1], "pressurised_at_rest": list(pressurised)}
    if not isinstance(valves, str):
        (difference, p_cv, used), valve_figure = valves
        figure.update(valve_figure)
        evidence["p_cv_pa"] = bounded_estimate("p_cv_pa", p_cv.value, p_cv.ci95, "Pa", bounds)
    runs: tuple[str, ...]
    if at_rest is not None:
        p_r, n_readings, rest_runs = at_rest
        runs = rest_runs
        if not isinstance(valves, str):
            refill = (p_r.value - difference.value, _hypot_interval(p_r, difference, -1.0))
            evidence["p_cv_refill_pa"] = bounded_estimate("p_cv_refill_pa", refill[0], refill[1], "Pa", bounds)
            runs = tuple(dict.fromkeys((*runs, *used)))
        figure.update(determined=True, detail=f"determined from {n_readings} readings at rest, the line vented, in "
                                              f"{len(rest_runs)} runs")
    else:
        assert not isinstance(valves, str)  # refused above when neither reading nor valves fit
        lo, hi = difference.ci95[0], difference.ci95[1] + p_cv.value
        value = difference.value + p_cv.value / 2.0
        p_r = bounded_estimate("return_gauge_pa", value, (lo, hi), "Pa", bounds)
        runs = used
        figure.update(determined=False, detail=(
            "not determined: in motion the refilling chambers fix only P_r less the refill valves' preload "
            f"({difference.value / 1e5:.3f} bar), so P_r is bracketed by that and the outlet valves' preload "
            f"({p_cv.value / 1e5:.3f} bar)" + _pressurised_note(pressurised) + f"; {RECORD_REST}, which reads P_r"))
    return Fit("fit_return_pressure_refill", {"return_gauge_pa": p_r}, tuple(runs), figure, evidence)


def _rest(readings: RestReadings, bounds: Bounds) -> tuple[tuple[Estimate, int, tuple[str, ...]] | None,
                                                     dict[str, float]]:
    """P_r from the readings at rest with the line vented (the number of readings, the
    runs), None without any; and the runs whose reading at rest found the line
    pressurised, with how far the line stood above the chambers (Pa)."""
    per_run, runs, pressurised = [], [], {}
    for run_id, reading in readings.items():
        values = {name: reading[name] for name in PRESSURES if name in reading and math.isfinite(reading[name])}
        if len(values) < 2 or not abs(reading.get("speed_rad_s", math.nan)) < REST_SPEED_RAD_S:
            continue
        excess = _line_excess_pa(values)
        if excess > REST_SPREAD_PA:
            pressurised[run_id] = excess
        elif max(values.values()) - min(values.values()) < REST_SPREAD_PA:
            per_run.append(list(values.values()))
            runs.append(run_id)
    if not per_run:
        return None, pressurised
    means = np.array([np.mean(v) for v in per_run])
    samples = np.concatenate([np.asarray(v, float) for v in per_run])
    value = float(np.mean(samples))
    half = REST_RESOLUTION_PA
    if means.size >= 2:
        half = max(half, float(stats.t.ppf(0.975, means.size - 1) * np.std(means, ddof=1) / math.sqrt(means.size)))
    estimate = bounded_estimate("return_gauge_pa", value, (value - half, value + half), "Pa", bounds)
    return (estimate, int(samples.size), tuple(runs)), pressurised


def _line_excess_pa(values: dict[str, float]) -> float:
    """How far the line (p_acc, p_motor) stands above the chambers at rest; 0 without both."""
    line = [values[name] for name in LINE if name in values]
    chambers = [values[name] for name in CHAMBERS if name in values]
    return max(line) - max(chambers) if line and chambers else 0.0


def _pressurised_note(pressurised: dict[str, float]) -> str:
    if not pressurised:
        return ""
    worst = max(pressurised.values())
    return (f"; the readings at rest of {len(pressurised)} run(s) ({', '.join(sorted(pressurised)[:3])}"
            f"{', ...' if len(pressurised) > 3 else ''}) found the line pressurised, up to {worst / 1e5:.2f} bar above "
            "the chambers (the accumulator still charged, or the motor's outlet held above the tank), where the "
            "chambers need not sit at the tank pressure")


def _hypot_interval(a: Estimate, b: Estimate, sign: float) -> tuple[float, float]:
    value = a.value + sign * b.value
    half = math.hypot(a.half_width, b.half_width)
    return value - half, value + half


def _valve_fit(records: Sequence[RunRecord], a_cap_m2: float, a_rod_m2: float):
    """((P_r - P_cv,refill, P_cv, run ids), figure) from the valve law, or why not."""
    runs = refill_runs(records)
    used = [(r, b) for r, b in ((r, _rows(r, a_cap_m2, a_rod_m2)) for r in runs) if b[1].size]
    x = np.concatenate([np.zeros((0, 3)), *(b[0] for _, b in used)])
    y = np.concatenate([np.zeros(0), *(b[1] for _, b in used)])
    run_of = np.concatenate([np.zeros(0, int), *(np.full(b[1].size, i) for i, (_, b) in enumerate(used))])
    keep = np.ones(y.size, bool)
    lower, upper = [-ATMOSPHERE_PA, 0.0, 0.0], [np.inf, np.inf, np.inf]
    for _ in range(3 if y.size else 0):
        values = bounded_lstsq(x[keep], y[keep], (lower, upper))
        residuals = y - x @ values
        sigma = 1.4826 * np.median(np.abs(residuals[keep] - np.median(residuals[keep])))
        keep = np.abs(residuals) <= OUTLIER_SIGMAS * max(sigma, 1.0)
    refills, deliveries = int(np.sum(keep & (x[:, 0] > 0))), int(np.sum(keep & (x[:, 0] == 0)))
    if refills < MIN_ROWS or deliveries < MIN_ROWS:
        return (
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
    difference = Estimate(float(values[0]), intervals[0], "Pa")
    p_cv = Estimate(float(values[1]), intervals[1], "Pa")
    refill = keep & (x[:, 0] > 0)
    figure = {
        **thinned({"flow_m3_s": np.sqrt(-x[refill, 2]), "chamber_pa": y[refill]}),
        "valve_pa_s2_m6": float(values[2]), "rows": (int(refill.sum()), int((keep & (x[:, 0] == 0)).sum())),
        "refill_difference_pa": difference.value,
    }
    return (difference, p_cv, tuple(r.run_id for r, _ in used)), figure




def _rows(r: RunRecord, a_cap_m2: float, a_rod_m2: float) -> tuple[np.ndarray, np.ndarray]:
    """Design rows [P_r - P_cv,refill, P_cv, a] and targets of one run: refilling rows p = (P_r - P_cv,refill) - a Q^2,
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
        rows += [np.column_stack([np.ones(refill.sum()), np.zeros(refill.sum()), -q2[refill]]),
                 np.column_stack([np.zeros(deliver.sum()), np.ones(deliver.sum()), q2[deliver]])]
        targets += [p[refill], (p - line)[deliver]]
    return np.concatenate(rows), np.concatenate(targets)
