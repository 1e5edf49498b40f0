"""What the report says, section by section, mirroring the paper's Sections 4 and 5; a
figure the archive has no runs for is replaced by a sentence naming the runs to add."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from campaign.analysis.identification import ArchiveIdentification
from campaign.analysis.usable import Unusable
from campaign.report import figure_runs
from campaign.report.acceptance import FAIL, PASS, Verdict
from campaign.report.archive_comparison import ArchiveComparison
from campaign.report.html import Cell, Section, Table
from campaign.report.identification_figures import identification_figures
from campaign.report.plotting import ReportFigure, conditions_label, decimals_for, unit_text
from campaign.report.run_comparison import COMPARISON_RATE_HZ
from campaign.report.run_index import IndexedRun
from campaign.report.run_table import FLAT_FRACTION
from campaign.report.shading import SHADING_RULE, nrmse_cell
from campaign.report.validation_figures import (
    accumulator_figure,
    eta_v_figure,
    loops_figure,
    time_figure,
)
from model.comparison.start import LEAD_IN_CYCLES
from model.identification import Estimate
from model.parameters import ParameterSet

CHANNEL_HEADINGS = {
    "force_n": "F", "p_cap_pa": "p_cap", "p_rod_pa": "p_rod", "p_acc_pa": "p_line", "p_motor_pa": "p_motor",
    "speed_rad_s": "ω", "voltage_v": "U", "current_a": "I", "torque_nm": "T", "power_reg_w": "P_reg",
}
CHANNEL_KEY = ("Channels: F force, p_cap/p_rod chambers, p_line accumulator port, p_motor motor inlet, ω speed, "
               "U voltage, I current, T shaft torque, P_reg regenerated power.")
MARKS = {PASS: " ✓", FAIL: " ✗"}
"""The verdict beside a shaded NRMSE: within its limit, or not."""
IDENTIFIED = (  # parameter, what, paper equation and figure, the paper's value
    ("k_v", "voltage constant", "Eq 32, Fig 5a", "0.9256"),
    ("r_in_ohm", "internal resistance", "Eq 32, Fig 5a", "5.6"),
    ("k_t", "torque constant", "Eq 38, Fig 5b", "0.9246"),
    ("c_v_nm_s_rad", "viscous friction", "Eqs 33-37, Fig 6", "0.018"),
    ("j_t_kg_m2", "shaft inertia", "Eq 26", "not given"),
    ("eta_v_nominal", "nominal volumetric efficiency", "Eqs 18-19, Fig 18", "not given"),
)


def method_section(params_origin: str) -> Section:
    return Section("method", "How measured and predicted are compared", [
        f"Prediction: {params_origin}. Each sine and open-circuit run is predicted by the model driven by the run's "
        "own measured displacement (low-pass filtered at 30 Hz and differentiated for the velocity), both compared "
        f"on a grid of block means of at most {COMPARISON_RATE_HZ:g} Hz. The model starts from rest, so a run "
        f"recorded in motion is preceded by {LEAD_IN_CYCLES} copies of its last whole cycle; the settled response is "
        "compared over the run's "
        "settled whole cycles (those after which every cycle's mean shaft speed stays within 0.5 % of the last "
        "one's).",
        "NRMSE per channel = RMS(measured − predicted) / (max − min of measured), over those cycles: 0 is a "
        "perfect prediction; a prediction right on average that misses the ripple scores about 0.3. A channel "
        f"whose measured range is below {100 * FLAT_FRACTION:g} % of its sensor's full scale (the current of an "
        "open-circuit run) has no NRMSE (shown as —).",
        "Units: pressures in bar gauge on the figures (Pa in metrics.json), speed in rad/s, force in kN (N in "
        "metrics.json), displacement in mm (m), power in W. Efficiency = mean(U²/R_L) / mean(F v) (Eqs 30-31).",
    ])


def summary_section(comparison: ArchiveComparison, skipped: Sequence[Unusable], verdict: Verdict,
                    runs_in_archive: int) -> Section:
    channels = compared_channels(comparison)
    rows = []
    for label, pick in (("median", np.median), ("worst", np.max)):
        row: list = [label]
        for c in channels:
            values = [m["nrmse"][c] for m in comparison.metrics if m["nrmse"].get(c) is not None]
            row.append(nrmse_cell(float(pick(values))) if values else "—")
        rows.append(row)
    rows.append(["limit", *(_limit(verdict, c) for c in channels)])
    rows.append(["runs within", *(_within(verdict, c) for c in channels)])
    kinds: dict[str, int] = {}
    for m in comparison.metrics:
        kinds[m["kind"]] = kinds.get(m["kind"], 0) + 1
    counted = ", ".join(f"{n} {k.replace('_', '-')}" for k, n in sorted(kinds.items()))
    return Section("summary", "Summary", [
        f"Verdict: {verdict.sentence()}",
        f"The archive holds {runs_in_archive} run files, each listed in the run index at the end. "
        f"{len(comparison.metrics)} runs compared ({counted or 'none'}); {len(skipped)} not compared (listed with "
        "the reason). The table gives the NRMSE of each channel over the compared runs, the acceptance limit and "
        "how many runs are within it; the per-run tables follow the figures.",
    ], [Table("NRMSE over the compared runs", ["statistic", *(CHANNEL_HEADINGS[c] for c in channels)], rows,
              note=f"{SHADING_RULE} {CHANNEL_KEY}")])


def verdict_section(verdict: Verdict) -> Section:
    acceptance = verdict.acceptance
    return Section("verdict", "Verdict against the acceptance criteria", [
        f"Acceptance criteria: {acceptance.source} (regen report --acceptance FILE gives another). A run passes a "
        "channel when the channel's NRMSE is at most the file's limit for it; a run passes when every channel with "
        "a limit passes; the archive passes when every compared run passes. A channel without a limit, or without "
        "an NRMSE (measured range too small), is not judged; runs not compared are listed, not judged.",
        "Shading and verdict say different things. The shading is a fixed scale, the same on every regen report, "
        "for reading the tables at a glance: how close the prediction is. The verdict is whether it is close "
        "enough, by the limits of the acceptance file: ✓ within the limit, ✗ beyond it.",
        f"Overall: {verdict.sentence()}",
    ], [Table("Verdict per channel", ["channel", "name", "NRMSE limit", "runs within the limit", "verdict"],
              [[CHANNEL_HEADINGS.get(c, c), c, f"{limit:g}", _within(verdict, c), verdict_cell(_channel_verdict(verdict, c))]
               for c, limit in acceptance.nrmse_max.items()], text_columns=2)])


def run_index_section(index: Sequence[IndexedRun]) -> Section:
    rows: list[list[str | Cell]] = [
        [str(r.number), r.run_id, r.kind, r.conditions, r.identification or "—", verdict_cell(r.comparison), r.file]
        for r in index]
    return Section("run-index", "Run index", [
        f"Every run file of the archive ({len(index)}), numbered in the archive's order: what the identification "
        "took from it (the estimates it entered; \"offline\": the generator alone, Figs 7-8), and whether it was "
        "compared with its verdict, or why not.",
    ], [Table("Runs of the archive", ["#", "run", "kind", "conditions", "identification used it for",
                                      "comparison and verdict", "file"], rows, text_columns=7)])


def identification_section(result: ArchiveIdentification | None, problem: str, base: ParameterSet) -> list[Section]:
    heading = "Identification (paper Section 4)"
    if result is None:
        return [Section("identification", heading, [], [
            f"The archive cannot identify the parameters, so Figs 5a, 5b, 6 and 8 are not drawn: {problem}"])]
    ident = result.identification
    estimates = Table(
        f"Identified from {len(ident.runs_used)} runs (95 % confidence intervals)",
        ["parameter", "what", "paper", "value", "95 % interval", "unit", "base set", "paper's value"],
        [[name, what, where, *_value_interval(ident.online[name]), unit_text(ident.online[name].unit),
          f"{base[name]:.5g}", paper] for name, what, where, paper in IDENTIFIED],
        text_columns=3, note=f"base set: {base.name}, which gives the fixed parameters (areas, D_m, L_in, ...).",
    )
    offline = Table(
        "Offline generator (Figs 7-8) beside the online values",
        ["parameter", "offline", "95 % interval", "online"],
        [[name, *_value_interval(ident.offline[name]), f"{ident.online[name].value:.5g}"]
         for name in ("k_v", "r_in_ohm", "k_t")],
    )
    efficiencies = Table(
        "Per-run efficiencies over the settled cycles (Eqs 39-42)",
        ["run", "η_m", "η_cap", "η_v (Eq 42)", "P_in (W)", "P_cap (W)"],
        [[r.run_id, _pct(r.eta_m), _pct(r.eta_cap), _pct(r.eta_v), f"{r.mean_power_in_w:.1f}",
          f"{r.mean_power_captured_w:.1f}"] for r in ident.runs],
    )
    return [Section("identification", heading, [
        "The uncertain parameters identified from this archive, each method on the runs it needs. The prediction "
        "in the sections that follow uses them unless a parameter file was given.",
    ], [estimates, offline, *identification_figures(ident), efficiencies])]


def over_time_sections(comparison: ArchiveComparison) -> list[Section]:
    runs = comparison.traces
    excitations = figure_runs.by_excitation(runs)
    loads = figure_runs.by_load(runs)
    by_excitation: list = [
        time_figure("fig11-pressure", "Predicted and measured motor inlet pressure", "Fig 11", "p_motor_pa",
                    excitations, "Motor inlet pressure (bar, gauge) at each excitation, each at its lowest load and "
                    "smallest accumulator"),
        time_figure("fig12-speed", "Predicted and measured shaft speed", "Fig 12", "speed_rad_s", excitations,
                    "Shaft speed (rad/s) at each excitation"),
    ] if excitations else ["No loaded sine runs: add sine runs (the paper: 0.5 Hz/25 mm and 1 Hz/20 mm at 11 Ω, "
                           "0.16 L) for Figs 11-12."]
    if loads:
        common = conditions_label(loads[0].conditions, load=False)
        by_load: list = [
            time_figure("fig13-voltage", "Predicted and measured load voltage", "Fig 13", "voltage_v", loads,
                        f"Load voltage (V) at each load, at {common}"),
            time_figure("fig14-power", "Predicted and measured regenerated power", "Fig 14", "power_reg_w", loads,
                        f"Regenerated power U²/R_L (W) at each load, at {common}"),
            force_loops("fig15-loops-by-load", "Force loops by load resistance", "Fig 15", loads, "load_ohm"),
        ]
    else:
        by_load = ["No excitation and accumulator was run at two or more loads, so Figs 13-15 are not drawn: add "
                   "sine runs at several loads (the paper: 11, 20, 30 and 40 Ω at 1 Hz/25 mm)."]
    return [
        Section("excitation", "Pressure and speed by excitation (paper Section 5.1)", [], by_excitation),
        Section("load", "Voltage, power and damping force by load (paper Section 5.2)", [], by_load),
    ]


def force_loops(name: str, title: str, paper: str, runs: list, varied: str) -> ReportFigure | str:
    """The force loops of the runs that measured force_n, or why there are none."""
    with_force = [r for r in runs if "force_n/measured" in r.loop]
    if not with_force:
        return f"No force_n channel in these runs, so {paper}'s force loops are not drawn."
    return loops_figure(name, title, paper, with_force, varied)


def accumulator_section(comparison: ArchiveComparison) -> Section:
    runs = figure_runs.by_accumulator(comparison.traces)
    metrics = comparison.metrics_by_run
    if runs:
        blocks: list = [accumulator_figure(runs, metrics),
                        force_loops("fig20-loops-by-accumulator", "Force loops by accumulator capacity", "Fig 20",
                                    runs, "accumulator_l")]
    else:
        blocks = ["No excitation and load was run at two or more accumulator capacities, so Figs 16, 17 and 20 "
                  "are not drawn: add sine runs at several capacities (the paper: 0.16, 0.32, 0.50 and 0.75 L at "
                  "1 Hz/25 mm, 20 Ω)."]
    study = {r.run_id for r in runs}
    chosen = [m for m in comparison.metrics if m["run_id"] in study] or comparison.metrics
    which = (f"the accumulator study's, at {conditions_label(runs[0].conditions, accumulator=False)}" if runs
             else "every loaded sine run, whatever its excitation and load")
    rows = [{"load_ohm": m["conditions"].get("load_ohm"), "accumulator_l": m["conditions"]["accumulator_l"],
             "eta_v_measured": m["eta_v"]["measured"], "eta_v_predicted": m["eta_v"]["predicted"]} for m in chosen]
    if any(r["load_ohm"] for r in rows):
        blocks.append(eta_v_figure(rows, which))
    else:
        blocks.append("No loaded sine runs, so Fig 19 (volumetric efficiency) is not drawn.")
    return Section("accumulator", "Accumulator capacity and volumetric efficiency (paper Section 5.3)", [], blocks)


def run_tables_section(comparison: ArchiveComparison, verdict: Verdict, index: Sequence[IndexedRun]) -> Section:
    channels = compared_channels(comparison)
    numbers = {r.run_id: str(r.number) for r in index}
    verdicts = verdict.by_run()
    nrmse_rows: list[list[str | Cell]] = [["", "limit", "", *(_limit(verdict, c) for c in channels), ""]]
    for m in comparison.metrics:
        judged = verdicts[m["run_id"]]
        nrmse_rows.append([numbers.get(m["run_id"], ""), m["run_id"], conditions_label(m["conditions"]),
                           *(_judged_cell(m["nrmse"], c, judged.channels) for c in channels),
                           verdict_cell(judged.verdict or "not judged")])
    value_rows = [[m["run_id"], _pair(m["mean_power_w"], "{:.1f}"), _pair(m["efficiency"], "{:.1%}"),
                   _pair(m["eta_v"], "{:.1%}"), _pair(m["peak_force_compression_n"], "{:.2f}", 1e-3),
                   _pair(m["peak_force_extension_n"], "{:.2f}", 1e-3)] for m in comparison.metrics]
    return Section("runs", "Per-run metrics", [
        "Measured / predicted over each run's settled whole cycles; the window is in metrics.json.",
    ], [
        Table("NRMSE per channel, with the verdict",
              ["#", "run", "conditions", *(CHANNEL_HEADINGS[c] for c in channels), "verdict"], nrmse_rows,
              text_columns=3,
              note=f"{SHADING_RULE} ✓ within the channel's acceptance limit (first row), ✗ beyond it; no mark: "
                   f"not judged. — : measured range too small to normalise by; blank: not recorded. #: the run's "
                   f"number in the run index. {CHANNEL_KEY}"),
        Table("Power, efficiency and peak damping force (measured / predicted)",
              ["run", "mean power (W)", "efficiency", "η_v (Fig 18)", "peak compression (kN)",
               "peak extension (kN)"], value_rows),
    ])


def compared_channels(comparison: ArchiveComparison) -> list[str]:
    return [c for c in CHANNEL_HEADINGS if any(c in m["nrmse"] for m in comparison.metrics)]


def skipped_section(skipped: Sequence[Unusable]) -> Section:
    if not skipped:
        return Section("skipped", "Runs not compared", [
            "Every sine and open-circuit run was compared; the offline runs enter the identification (run index)."])
    return Section("skipped", "Runs not compared", [], [
        Table("Runs left out, with the reason", ["run", "reason"], [[s.run_id, s.reason] for s in skipped],
              text_columns=2)])


def _value_interval(e: Estimate) -> tuple[str, str]:
    d = decimals_for(e.ci95)
    return f"{e.value:.{d}f}", f"[{e.ci95[0]:.{d}f}, {e.ci95[1]:.{d}f}]"


def _judged_cell(nrmse: dict, channel: str, judged: dict[str, str]) -> str | Cell:
    if channel not in nrmse:
        return ""
    return nrmse_cell(nrmse[channel], mark=MARKS.get(judged.get(channel, ""), ""))


def verdict_cell(text: str) -> Cell:
    """A verdict ('pass', 'fail: p_acc_pa', ...) drawn as one; other text as it is."""
    word = text.split(":")[0]
    return Cell(text, word if word in (PASS, FAIL) else "")


def _limit(verdict: Verdict, channel: str) -> str:
    limit = verdict.acceptance.nrmse_max.get(channel)
    return "not judged" if limit is None else f"≤ {limit:g}"


def _within(verdict: Verdict, channel: str) -> str:
    passed, judged = verdict.channel_counts(channel)
    return f"{passed} of {judged}" if judged else "—"


def _channel_verdict(verdict: Verdict, channel: str) -> str:
    passed, judged = verdict.channel_counts(channel)
    return "not judged" if not judged else PASS if passed == judged else FAIL


def _pair(pair: dict, fmt: str, scale: float = 1.0) -> str:
    if pair["measured"] is None:
        return "—"
    return f"{fmt.format(scale * pair['measured'])} / {fmt.format(scale * pair['predicted'])}"


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"
