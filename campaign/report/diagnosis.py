"""`regen diagnose --report DIR`: what the simulation gets wrong and what the diagnosis
found, as one self-contained HTML page (figures embedded) plus the figures as PNG.

The page opens with how far the model is from the rig (held-out error in multiples of the
noise and in units, where it concentrates). Figures: held-out NRMSE before and after; the candidate ranking; residuals over time per
held-out run and channel; residuals over one averaged cycle; how the residuals' bias
depends on the conditions; the balance residuals with their sparse fits. Tables: the
split, the findings, the ranking, per-run metrics, mean power and efficiency.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from campaign.report.html import Cell, Section, Table, document
from campaign.report.plotting import COLOURS, ReportFigure, legend_below, new_figure, rendered, scaled
from campaign.report.shading import SHADING_RULE, nrmse_cell
from daq.atomic import write_atomic
from model.comparison.measured_run import MeasuredRun
from model.diagnosis import Diagnosis
from model.diagnosis.balances import BALANCE_UNITS, balance_data
from model.diagnosis.findings import held_out_nrmse
from model.diagnosis.gain import power_efficiency
from model.diagnosis.metrics import (
    CONDITIONS,
    channel_metrics,
    condition_dependence,
    cycle_residual,
)
from model.diagnosis.sparse import term_prediction
from model.progress import Progress, counted
from model.vocabulary import COMPARED_CHANNELS, axis_label

HTML_NAME = "diagnosis.html"


def write_report(out: Path, diagnosis: Diagnosis, runs: list[MeasuredRun], payload: dict, nominal_source: str,
                 progress: Progress | None = None) -> Path:
    """DIR/diagnosis.html and DIR/<figure>.png; returns the HTML's path; progress counts the figures."""
    out.mkdir(parents=True, exist_ok=True)
    figures = _figures(diagnosis, runs, progress)
    for f in figures.values():
        write_atomic(out / f"{f.name}.png", f.png)
    sections = _sections(diagnosis, payload, figures, nominal_source)
    meta = [("result", payload["summary"]), ("held-out error", _error_line(payload["model_error"])),
            ("archive runs", f"{len(diagnosis.prepared)} ({len(diagnosis.split.train)} training, "
                             f"{len(diagnosis.split.held_out)} held out)"),
            ("nominal model", nominal_source)]
    html = document("regen diagnose: where the model departs from the rig, and why",
                    "Residuals of the nominal model, the candidate mechanisms ranked on held-out runs, "
                    "and the gain of the extended model.", meta, sections)
    return write_atomic(out / HTML_NAME, html)


def _error_line(errors: dict) -> str:
    """The held-out error of the calibrated nominal and the final model, per channel in noise multiples."""
    def one(e: dict) -> str:
        return ", ".join(f"{c} {v['noise_multiple']:.1f}x ({v['rms_error']})" for c, v in e["channels"].items())
    return (f"calibrated nominal {errors['nominal']['noise_multiple']:.1f}x the noise: {one(errors['nominal'])}; "
            f"final {errors['final']['noise_multiple']:.1f}x: {one(errors['final'])}")


def _figures(d: Diagnosis, runs: list[MeasuredRun], progress: Progress | None) -> dict[str, ReportFigure]:
    drawers = [_gain_figure, _ranking_figure, _residual_figure, _cycle_figure, _conditions_figure,
               lambda d: _balance_figure(d, runs)]
    figs = [draw(d) for draw in counted(drawers, len(drawers), progress)]
    return {f.name: f for f in figs if f is not None}


def _channels(d: Diagnosis) -> list[str]:
    present = {c for r in d.prepared.values() for c in r.channels}
    return [c for c in COMPARED_CHANNELS if c in present]


def _gain_figure(d: Diagnosis) -> ReportFigure:
    held = d.held_out
    before, after = held_out_nrmse(held, d.baseline.predictions), held_out_nrmse(held, d.final.predictions)
    channels = list(before)
    noise = [np.sqrt(np.mean([(r.noise_std[c] / r.scale[c]) ** 2 for r in held if c in r.channels])) for c in channels]
    fig, axes = new_figure(1, 1, row_height_in=3.2)
    ax = axes[0, 0]
    x = np.arange(len(channels))
    ax.bar(x - 0.2, np.array([before[c] for c in channels]) * 100, 0.4, label="nominal model", color=COLOURS[6])
    ax.bar(x + 0.2, np.array([after[c] for c in channels]) * 100, 0.4, label="extended model", color=COLOURS[0])
    ax.plot(x, np.array(noise) * 100, "k_", markersize=18, label="noise floor")
    ax.set_xticks(x, channels, rotation=20)
    ax.set_ylabel("held-out NRMSE (% of range)")
    ax.legend()
    return rendered(fig, "heldout_nrmse", "Held-out NRMSE per channel, before and after", "diagnosis",
                    "RMS over the held-out runs of each run's NRMSE (RMS error over the measured range), for the "
                    "calibrated nominal model and the model with the selected extensions; the black mark is the NRMSE a "
                    "perfect model would have, the measurement noise over the range.")


def _ranking_figure(d: Diagnosis) -> ReportFigure | None:
    rounds = [r for r in d.rounds if r.candidates]
    if not rounds:
        return None
    fig, axes = new_figure(1, len(rounds), row_height_in=3.4)
    for ax, rnd in zip(axes[0], rounds):
        names = [c.added for c in rnd.candidates][::-1]
        gains = [max(c.comparison.relative_gain, -0.5) * 100 for c in rnd.candidates][::-1]
        colours = [_candidate_colour(rnd, c) for c in rnd.candidates][::-1]
        ax.barh(names, gains, color=colours)
        ax.axvline(0, color="k", linewidth=0.8)
        ax.set_xlabel("cut in weighted held-out error (%)")
        ax.set_title(f"round {rnd.number}: against {rnd.reference.extension.label()}")
    return rendered(fig, "ranking", "Candidate mechanisms ranked on held-out runs", "diagnosis",
                    "Each candidate fitted on the training runs (on top of those accepted before, from round 2), "
                    "then compared with the round's reference model on the held-out runs. Green: accepted; "
                    "orange: significant but contradicted by its balance; blue: significant, not needed; grey: "
                    "not significant against the measurement noise (losses are drawn at -50 % at most).")


def _candidate_colour(rnd, cand) -> str:
    if rnd.accepted is cand:
        return COLOURS[2]
    if cand.contradiction:
        return COLOURS[4]
    return COLOURS[0] if cand.significant else COLOURS[6]


def _residual_figure(d: Diagnosis) -> ReportFigure:
    channels = _channels(d)
    rows = (len(channels) + 1) // 2
    fig, axes = new_figure(rows, 2, row_height_in=2.0)
    for i, c in enumerate(channels):
        ax = axes[i // 2, i % 2]
        for k, run in enumerate(d.held_out):
            if c not in run.channels:
                continue
            colour = COLOURS[k % len(COLOURS)]
            ax.plot(run.time_s, scaled(c, run.measured[c] - d.baseline.predictions[run.run_id][c]), color=colour,
                    linestyle="--", linewidth=0.8, label=f"{run.run_id} nominal")
            ax.plot(run.time_s, scaled(c, run.measured[c] - d.final.predictions[run.run_id][c]), color=colour,
                    linewidth=0.8, label=f"{run.run_id} extended")
        ax.set_ylabel(axis_label(c).replace("(", "residual ("), fontsize=7)
        ax.set_xlabel("time (s)")
    for j in range(len(channels), rows * 2):
        axes[j // 2, j % 2].set_visible(False)
    legend_below(fig, axes[0, 0], ncols=2)
    return rendered(fig, "residuals", "Residuals on the held-out runs, per channel", "diagnosis",
                    "Measured minus predicted over time for each held-out run: dashed the nominal model, solid "
                    "the extended model. A residual that stays away from zero, or repeats with the cycle, is "
                    "structure the model lacks.")


def _cycle_figure(d: Diagnosis) -> ReportFigure | None:
    channels = _channels(d)
    rows = (len(channels) + 1) // 2
    fig, axes = new_figure(rows, 2, row_height_in=2.0)
    drawn = False
    for k, run in enumerate(d.prepared.values()):
        cyc = cycle_residual(run, d.baseline.predictions[run.run_id])
        if cyc is None:
            continue
        drawn = True
        for i, c in enumerate(channels):
            if c in cyc:
                phase = (np.arange(cyc[c].size) + 0.5) / cyc[c].size
                axes[i // 2, i % 2].plot(phase, scaled(c, cyc[c]), color=COLOURS[k % len(COLOURS)],
                                         linewidth=0.9, label=run.run_id)
    if not drawn:
        return None
    for i, c in enumerate(channels):
        axes[i // 2, i % 2].set_ylabel(axis_label(c).replace("(", "residual ("), fontsize=7)
        axes[i // 2, i % 2].set_xlabel("phase of the excitation cycle")
    for j in range(len(channels), rows * 2):
        axes[j // 2, j % 2].set_visible(False)
    legend_below(fig, axes[0, 0], ncols=4)
    return rendered(fig, "cycle_residuals", "Nominal model's residual over one averaged cycle", "diagnosis",
                    "Measured minus predicted by the nominal model, folded on the excitation period and averaged "
                    "over each run's whole cycles (phase 0: the piston at full extension, about to compress).")


def _conditions_figure(d: Diagnosis) -> ReportFigure | None:
    runs = list(d.prepared.values())
    varying = [c for c in CONDITIONS if len({r.conditions()[c] for r in runs}) > 1]
    if not varying:
        return None
    before = {r.run_id: channel_metrics(r, d.baseline.predictions[r.run_id]) for r in runs}
    after = {r.run_id: channel_metrics(r, d.final.predictions[r.run_id]) for r in runs}
    fig, axes = new_figure(1, len(varying), row_height_in=3.2)
    for ax, cond in zip(axes[0], varying):
        for i, c in enumerate(_channels(d)):
            xs = [r.conditions()[cond] for r in runs if c in r.channels and r.conditions()[cond] is not None]
            ys = [before[r.run_id][c].bias_fraction * 100 for r in runs if c in r.channels and r.conditions()[cond] is not None]
            ya = [after[r.run_id][c].bias_fraction * 100 for r in runs if c in r.channels and r.conditions()[cond] is not None]
            ax.plot(xs, ys, "o", color=COLOURS[i % len(COLOURS)], label=f"{c} nominal")
            ax.plot(xs, ya, "x", color=COLOURS[i % len(COLOURS)], label=f"{c} extended")
        ax.set_xlabel(cond)
        ax.set_ylabel("mean residual (% of range)")
    _conditions_legend(fig, _channels(d))
    return rendered(fig, "conditions", "How the residuals depend on the conditions", "diagnosis",
                    "Mean of measured minus predicted per run, as a percentage of the channel's range, against each "
                    "condition that varies across the runs: circles the nominal model, crosses the extended one.")


def _conditions_legend(fig, channels: list[str]) -> None:
    """Under the panels, never over the points: one entry per channel (its colour) and one per model (its marker)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=COLOURS[i % len(COLOURS)], marker="s", linestyle="", label=c)
               for i, c in enumerate(channels)]
    handles += [Line2D([], [], color="k", marker=m, linestyle="", label=f"{label} model")
                for m, label in (("o", "nominal"), ("x", "extended"))]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), fontsize=7)


def _balance_figure(d: Diagnosis, runs: list[MeasuredRun]) -> ReportFigure | None:
    fits = d.nominal_fits
    if not fits:
        return None
    by_id = {r.run_id: r for r in runs}
    data = [b for run_id in d.split.train for b in balance_data(by_id[run_id], d.calibrated_nominal)]
    fig, axes = new_figure(len(fits), 1, row_height_in=2.3)
    for ax, (balance, fit) in zip(axes[:, 0], fits.items()):
        y, pred = term_prediction(fit, [b for b in data if b.balance == balance])
        ax.plot(y, color=COLOURS[6], linewidth=0.8, label="residual from measured signals")
        terms = ", ".join(t.name for t in fit.selected) or "no term selected"
        ax.plot(pred, color=COLOURS[1], linewidth=1.0, label=f"sparse fit: {terms}")
        ax.set_ylabel(f"{balance} ({BALANCE_UNITS[balance]})", fontsize=7)
        ax.set_xlabel("training samples, run after run (band-limited, 40 Hz)")
        ax.legend(fontsize=6)
    return rendered(fig, "balances", "Balance residuals of the nominal model and their sparse fits", "diagnosis",
                    "Each balance the model writes (rotor torque, generator circuit, motor-node flow) evaluated "
                    "with the measured signals in place of the model's states; what is left is what the equations "
                    "miss. Red: the few terms the stepwise sparse regression selects.")


def _sections(d: Diagnosis, payload: dict, figures: dict[str, ReportFigure], nominal_source: str) -> list[Section]:
    fig = lambda name: [figures[name]] if name in figures else []  # noqa: E731
    return [
        Section("summary", "Result", [payload["summary"], f"Nominal model: {nominal_source}."],
                [_findings_table(payload), *fig("heldout_nrmse"), _power_table(d)]),
        Section("split", "Training and held-out runs", [d.split.rule], [_split_table(d)]),
        Section("wrong", "What the nominal model gets wrong", [],
                [*fig("residuals"), *fig("cycle_residuals"), *fig("conditions"), _trend_table(d), _metrics_table(d)]),
        Section("causes", "Candidate causes", [], [*fig("ranking"), _ranking_table(payload)]),
        Section("beyond-library", "Beyond the library: balance residuals", [], fig("balances")),
        Section("unexplained", "What is left", [u["description"] for u in payload["unexplained"]]
                or ["Nothing the diagnosis can resolve is left."], []),
    ]


def _findings_table(payload: dict) -> Table | str:
    if not payload["findings"]:
        return "No finding: no library cause beats both the measurement noise and the model's discrepancy."
    rows = []
    for f in payload["findings"]:
        params = "; ".join(f"{k} = {v:.4g} [{f['ci95'][k][0]:.4g}, {f['ci95'][k][1]:.4g}] {f['units'][k]}"
                           for k, v in f["parameters"].items() if k in f["ci95"])
        rows.append([f["cause"], f["balance"], f["term"], params, ", ".join(f["alternatives"]) or "-",
                     f["separating_measurement"] or "-", f["evidence"]])
    return Table("Findings, best first", ["cause", "balance", "term", "parameters (95 % CI)", "alternatives",
                                          "separating measurement", "evidence"], rows, text_columns=7)


def _split_table(d: Diagnosis) -> Table:
    rows = [[run_id, "held out" if run_id in d.split.held_out else "training",
             *(_fmt(d.prepared[run_id].conditions()[c]) for c in CONDITIONS)] for run_id in d.prepared]
    return Table("Runs", ["run", "use", *CONDITIONS], rows, text_columns=2)


def _metrics_table(d: Diagnosis) -> Table:
    rows: list[list[str | Cell]] = []
    for run in d.prepared.values():
        before = channel_metrics(run, d.baseline.predictions[run.run_id])
        after = channel_metrics(run, d.final.predictions[run.run_id])
        use = "held out" if run.run_id in d.split.held_out else "training"
        for c in run.channels:
            b, a = before[c], after[c]
            rows.append([run.run_id, use, c, nrmse_cell(b.nrmse, 4), nrmse_cell(a.nrmse, 4),
                         f"{100 * b.bias_fraction:+.2f}", f"{1e3 * b.phase_lag_s:+.2f}", f"{b.noise_nrmse:.4f}"])
    return Table("Per run and channel", ["run", "use", "channel", "NRMSE nominal", "NRMSE extended",
                                         "bias nominal (% range)", "phase lag nominal (ms)", "noise NRMSE"], rows,
                 text_columns=3, note=f"{SHADING_RULE} Noise NRMSE: what a perfect model would score, the "
                                      "measurement noise over the range. Phase lag: positive when the measurement "
                                      "lags the prediction.")


def _trend_table(d: Diagnosis) -> Table | str:
    runs = list(d.prepared.values())
    rows = []
    for label, outcome in (("nominal", d.baseline), ("extended", d.final)):
        metrics = {r.run_id: channel_metrics(r, outcome.predictions[r.run_id]) for r in runs}
        for channel, trends in condition_dependence(runs, metrics).items():
            rows += [[label, channel, t.condition, f"{100 * t.slope:+.4g}", f"{t.correlation:+.2f}", str(t.runs)]
                     for t in trends]
    if not rows:
        return "No condition varies over three or more runs: no trend to fit."
    return Table("Trend of each channel's mean residual with the conditions (least-squares line over all runs)",
                 ["model", "channel", "condition", "slope (% of range per unit)", "correlation", "runs"], rows,
                 text_columns=3)


def _power_table(d: Diagnosis) -> Table:
    rows = []
    for run in d.held_out:
        m = power_efficiency(run, run.measured)
        b = power_efficiency(run, d.baseline.predictions[run.run_id])
        a = power_efficiency(run, d.final.predictions[run.run_id])
        if m is None or b is None or a is None:
            continue
        rows.append([run.run_id, f"{m.mean_power_w:.1f}", f"{b.mean_power_w:.1f}", f"{a.mean_power_w:.1f}",
                     f"{100 * m.efficiency:.2f}", f"{100 * b.efficiency:.2f}", f"{100 * a.efficiency:.2f}"])
    return Table("Mean regenerated power and efficiency on the held-out runs",
                 ["run", "power measured (W)", "nominal (W)", "extended (W)", "efficiency measured (%)",
                  "nominal (%)", "extended (%)"], rows)


def _ranking_table(payload: dict) -> Table:
    rows = []
    for rnd in payload["ranking"]:
        for c in rnd["candidates"]:
            rows.append([str(rnd["round"]), c["cause"], f"{100 * c['relative_gain']:.1f}", f"{c['z']:.1f}",
                         f"{c['t_units']:.1f} ({c['units_improved']}/{c['units']})",
                         "yes" if c["significant"] else "no", c["contradiction"] or "-",
                         "accepted" if rnd["accepted"] == c["cause"] else ""])
    return Table("Candidates per round (against the round's reference model)",
                 ["round", "cause", "cut in held-out error (%)", "z (noise)", "t (cycles better)", "significant",
                  "contradiction", "outcome"], rows,
                 text_columns=2)


def _fmt(value) -> str:
    return "-" if value is None else f"{value:g}"
