"""The validation figures (the paper's Section 5), measured solid and predicted dashed:
Figs 11-14 over time, Figs 15 and 20 force loops, Figs 16-17 the accumulator study and
Fig 19 the volumetric efficiency by accumulator. Drawn from RunTraces (traces.py) and
the per-run metrics (metrics.py)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from campaign.report.plotting import (
    COLOURS,
    MEASURED,
    PREDICTED,
    ReportFigure,
    conditions_label,
    label,
    legend_below,
    new_figure,
    new_mosaic,
    panel_letter,
    rendered,
    scaled,
)
from campaign.report.traces import TIME_CYCLES, RunTraces
from model.etav import by_accumulator

MIN_SPAN_PP = 5.0
"""The efficiency axis spans at least this many percentage points, so that 0.1 pp does not look like a trend."""
TIME_NOTE = (f"The last {TIME_CYCLES} settled cycles of each run, measured (solid) and predicted (dashed) by the model "
             "driven by the run's measured displacement; time from the start of the cycles shown.")

if TYPE_CHECKING:
    from matplotlib.typing import HashableList


def time_figure(name: str, title: str, paper: str, channel: str, runs: Sequence[RunTraces], what: str) -> ReportFigure:
    """One panel per run of one channel over time."""
    cols = 1 if len(runs) == 1 else 2
    rows = -(-len(runs) // cols)
    fig, axes = new_figure(rows, cols, width_in=9.0 if cols == 2 else 6.0)
    for i, ax in enumerate(axes.flat):
        if i >= len(runs):
            ax.set_visible(False)
            continue
        t = runs[i].time
        ax.plot(t["time_s"], scaled(channel, t[f"{channel}/measured"]), color=COLOURS[0], label="measured", **MEASURED)
        ax.plot(t["time_s"], scaled(channel, t[f"{channel}/predicted"]), color=COLOURS[1], label="predicted",
                **PREDICTED)
        ax.set(title=f"{panel_letter(i)} {conditions_label(runs[i].conditions)}", xlabel="time (s)",
               ylabel=label(channel))
    legend_below(fig, axes[0, 0], ncols=2)
    runs_text = "; ".join(f"{panel_letter(i)} {r.run_id}" for i, r in enumerate(runs))
    caption = f"{what}. {TIME_NOTE} Runs: {runs_text}."
    return rendered(fig, name, title, paper, caption)


def loops_figure(name: str, title: str, paper: str, runs: Sequence[RunTraces], varied: str) -> ReportFigure:
    """(a) force-displacement and (b) force-velocity over the last settled cycle, one colour per run."""
    fig, axes = new_figure(1, 2, width_in=10.0, row_height_in=4.0)
    for colour, r in zip(COLOURS, runs):
        tag = _varied_label(r, varied)
        for ax, x in zip(axes[0], ("displacement_m", "velocity_m_s")):
            ax.plot(scaled(x, r.loop[f"{x}/measured"]), scaled("force_n", r.loop["force_n/measured"]), color=colour,
                    label=f"{tag} measured", **MEASURED)
            ax.plot(scaled(x, r.loop[f"{x}/predicted"]), scaled("force_n", r.loop["force_n/predicted"]),
                    color=colour, alpha=0.8, label=f"{tag} predicted", **PREDICTED)
    for ax, x, letter in zip(axes[0], ("displacement_m", "velocity_m_s"), "ab"):
        ax.set(title=f"({letter}) force-{x.split('_')[0]} loops", xlabel=label(x), ylabel=label("force_n"))
    legend_below(fig, axes[0, 0], ncols=len(runs))
    common = conditions_label(runs[0].conditions, load=varied != "load_ohm", accumulator=varied != "accumulator_l")
    caption = (
        f"Damping force against piston displacement (a) and velocity (b), + = compression, over the last settled "
        f"cycle of each run at {common}, by {'load' if varied == 'load_ohm' else 'accumulator capacity'}: measured "
        f"(solid; the paper shows these) and predicted (dashed). Velocity from the filtered displacement. "
        f"Runs: {', '.join(r.run_id for r in runs)}."
    )
    return rendered(fig, name, title, paper, caption)


def accumulator_figure(runs: Sequence[RunTraces], metrics: dict[str, dict]) -> ReportFigure:
    """Pressure, speed and power at each capacity, predicted (Fig 16) beside measured
    (Fig 17), and the efficiency at each capacity (Figs 16d, 17d)."""
    channels = ("p_motor_pa", "speed_rad_s", "power_reg_w")
    sources = (("predicted", "Fig 16", PREDICTED), ("measured", "Fig 17", MEASURED))
    layout: list[HashableList[str]] = [[f"{c}/{s}" for s, _, _ in sources] for c in channels]
    layout.append(["efficiency", "efficiency"])
    fig, axes = new_mosaic(layout, width_in=10.0, row_height_in=2.5)
    for row, channel in enumerate(channels):
        for source, figure, style in sources:
            ax = axes[f"{channel}/{source}"]
            for colour, r in zip(COLOURS, runs):
                ax.plot(r.time["time_s"], scaled(channel, r.time[f"{channel}/{source}"]), color=colour,
                        label=_varied_label(r, "accumulator_l"), **style)
            ax.set(title=f"{figure}{'abc'[row]}: {source}", xlabel="time (s)", ylabel=label(channel))
    legend_below(fig, axes[f"{channels[0]}/measured"], ncols=len(runs))
    eff = axes["efficiency"]
    capacity = [r.conditions["accumulator_l"] for r in runs]
    shown = []
    for source, marker, colour in (("measured", "o-", COLOURS[0]), ("predicted", "s--", COLOURS[1])):
        values = [100 * (metrics[r.run_id]["efficiency"][source] or np.nan) for r in runs]
        eff.plot(capacity, values, marker, color=colour, label=source)
        shown += values
    lo, hi = np.nanmin(shown), np.nanmax(shown)
    pad = max(MIN_SPAN_PP - (hi - lo), 1.0) / 2
    eff.set(title="Figs 16d, 17d: power regeneration efficiency", xlabel="accumulator capacity (L)",
            ylabel="efficiency (%)", xticks=capacity, ylim=(lo - pad, hi + pad))
    eff.legend()
    common = conditions_label(runs[0].conditions, accumulator=False)
    caption = (
        f"The accumulator study at {common}: motor inlet pressure, shaft speed and regenerated power U²/R_L at each "
        f"capacity, predicted (left, Fig 16a-c) and measured (right, Fig 17a-c), over the last {TIME_CYCLES} settled "
        "cycles; bottom: the efficiency mean(U²/R_L) / mean(F v) at each capacity (Figs 16d, 17d). "
        f"Runs: {', '.join(r.run_id for r in runs)}."
    )
    return rendered(fig, "fig16-17-accumulator", "The effect of accumulator capacity", "Figs 16-17", caption)


def eta_v_figure(rows: Sequence[dict], which: str) -> ReportFigure:
    """Fig 19: mean measured and predicted eta_v of the loaded runs at each capacity, and each run.
    rows: load_ohm, accumulator_l, eta_v_measured, eta_v_predicted; which: what runs they are."""
    groups = by_accumulator(rows)
    fig, axes = new_figure(1, 1, width_in=6.5, row_height_in=3.8)
    ax = axes[0, 0]
    x = np.arange(len(groups))
    for offset, source, colour in ((-0.18, "measured", COLOURS[0]), (0.18, "predicted", COLOURS[1])):
        bars = ax.bar(x + offset, [100 * g[f"eta_v_{source}"] for g in groups], width=0.34, color=colour,
                      alpha=0.75, label=source)
        ax.bar_label(bars, fmt="%.1f", fontsize=7.5, padding=2)
        for i, g in enumerate(groups):
            each = [100 * r[f"eta_v_{source}"] for r in rows if r["load_ohm"] and r["accumulator_l"] == g["accumulator_l"]]
            ax.plot(np.full(len(each), i + offset), each, "k.", markersize=4)
    values = [v for g in groups for v in (g["eta_v_measured"], g["eta_v_predicted"])]
    ax.set(xticks=x, xticklabels=[f"{g['accumulator_l']:g} L ({g['runs']} run{'s' * (g['runs'] > 1)})" for g in groups],
           xlabel="accumulator capacity", ylabel="volumetric efficiency η_v (%)",
           ylim=(0.0, min(100 * max(values) + 12, 115)))  # from zero, as bars must: heights are compared
    ax.legend(loc="upper right", ncols=2)
    caption = (
        "Volumetric efficiency η_v = mean(Q_m) / mean(Q_T) over the settled cycles (Fig 18): Q_T from the piston "
        "velocity (A_cap v in compression, A_rod |v| in extension), Q_m = D_m ω / 2π from the shaft speed. The "
        f"same pipeline is applied to the measured and to the predicted displacement and speed. Runs: {which}. "
        "Bars: mean of the runs at each capacity (value in %); dots: each run."
    )
    return rendered(fig, "fig19-eta-v", "Volumetric efficiency by accumulator capacity", "Fig 19", caption)


def _varied_label(r: RunTraces, varied: str) -> str:
    value = r.conditions[varied]
    return f"{value:g} Ω" if varied == "load_ohm" else f"{value:g} L"
