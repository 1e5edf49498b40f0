"""`regen identify`: the paper's Section 4 over an archive, written as a parameter set.

Exit codes: 0 fine; 2 bad input (an archive that lacks the runs a method needs: the
message says which runs to add; a bad parameter file), nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_file, console, fail, json_to_stdout, parameters_from_cli, write_json

ROWS = (  # parameter, what it is, where in the paper
    ("k_v", "voltage constant", "Eq 32, Fig 5a"),
    ("r_in_ohm", "internal resistance", "Eq 32, Fig 5a"),
    ("k_t", "torque constant", "Eq 38, Fig 5b"),
    ("c_v_nm_s_rad", "viscous friction", "Eqs 33-37, Fig 6"),
    ("j_t_kg_m2", "shaft inertia", "Eq 26"),
    ("eta_v_nominal", "nominal volumetric efficiency", "Eqs 18-19, Fig 18"),
    ("c_gen_nm_s_rad", "generator drag (offline)", "Fig 8b"),
    ("return_gauge_pa", "tank (return) pressure", "not in the paper"),
)


EVIDENCE = {  # evidence term: what it is
    "coulomb_torque_nm": "Coulomb torque beside C_v (shaft misalignment)",
    "rectifier_drop_v": "rectifier forward drop beside k_V, R_in",
    "p_cv_pa": "check-valve preload, from the chamber pressures",
}


def identify_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files.")],
    out: Annotated[Path, typer.Option("--out", metavar="FILE.toml", help="Write the identified parameter set here.")],
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write the estimates, intervals and runs as JSON (- = stdout).")] = None,
    params: Annotated[Path | None, typer.Option(
        "--params", metavar="FILE.toml", help="Base parameter file (default: the paper's set).")] = None,
) -> None:
    """Identify k_V, R_in, k_T, C_v, J_t and the leakage from an archive (Section 4)."""
    from campaign.analysis.identification import (
        identification_json,
        identified_parameters,
        identify_archive,
    )
    from campaign.cli.progress import progress_bars
    from daq.atomic import write_atomic
    from model.identification import IdentificationError

    check_output_file(out)
    check_output_file(json_out, "--json")
    json_to_stdout(json_out)
    base = parameters_from_cli(params, [])
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")
    try:
        with progress_bars() as stages:
            result = identify_archive(archive, base, stages, model_form=True)
    except IdentificationError as exc:
        fail(f"archive {archive} cannot identify every parameter:\n" + str(exc))
    identified = identified_parameters(base, result)
    _print_estimates(result, base)
    _print_runs(result.identification.runs)
    for s in result.skipped:
        console.print(f"skipped {s.run_id}: {s.reason}", highlight=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, identified.to_toml(f"Parameter set identified from {archive} by regen identify\nbase: {base.name}"))
    console.print(f"wrote {out}", highlight=False, markup=False)
    if json_out is not None:
        write_json(json_out, identification_json(result))


def _print_estimates(result, base) -> None:
    from rich.table import Table

    ident = result.identification
    estimates = {**ident.online, "c_gen_nm_s_rad": ident.offline["c_gen_nm_s_rad"]}
    table = Table(title=f"identified from {result.archive} ({len(ident.runs_used)} runs)")
    intervals = ("95 % interval", "model-form 95 %")
    for col in ("parameter", "what", "paper", "value", *intervals, "unit", "default", "method", "runs"):
        table.add_column(col, justify="right" if col in ("value", *intervals, "default", "runs") else "left")
    methods = {name: ident.method_of(name) for name in ident.online}
    methods["c_gen_nm_s_rad"] = ident.offline
    for name, label, where in ROWS:
        if name not in estimates:
            continue
        e = estimates[name]
        table.add_row(name, label, where, f"{e.value:.5g}" + (" (bound)" if e.at_bound else ""),
                      f"[{e.ci95[0]:.5g}, {e.ci95[1]:.5g}]", _interval(ident.model_form.get(name, e.ci95), 5), e.unit,
                      f"{base[name]:.5g}", methods[name].method, str(len(methods[name].runs_used)))
    console.print(table)
    if ident.readings:
        console.print("model-form intervals: re-estimated under " + "; ".join(ident.readings)
                      + " (docs/identification.md)", markup=False)
    for e in estimates.values():
        if e.at_bound:
            console.print(e.note, highlight=False)
    _print_evidence(ident)
    _print_open(ident)
    offline = Table(title="offline generator (Figs 7-8) beside the online values")
    for col in ("parameter", "offline", "95 % interval", "online"):
        offline.add_column(col, justify="left" if col == "parameter" else "right")
    for name in ("k_v", "r_in_ohm", "k_t"):
        e = ident.offline[name]
        offline.add_row(name, f"{e.value:.5g}", f"[{e.ci95[0]:.5g}, {e.ci95[1]:.5g}]", f"{ident.online[name].value:.5g}")
    console.print(offline)
    speed = ident.fits["fit_viscous_friction_open_circuit"].figure["speed_range_rpm"]
    console.print(f"C_v fitted over {speed[0]:.0f}-{speed[1]:.0f} rpm; rotor fits agreed after "
                  f"{ident.rotor_rounds} rounds", highlight=False)


def _interval(interval: tuple[float, float], digits: int) -> str:
    return f"[{interval[0]:.{digits}g}, {interval[1]:.{digits}g}]"


def _print_evidence(ident) -> None:
    if not ident.evidence:
        return
    from rich.table import Table

    table = Table(title="evidence: terms fitted beside the paper's parameters, so that they stay unbiased")
    for col in ("term", "what", "value", "95 % interval", "model-form 95 %", "unit", "method"):
        table.add_column(col, justify="right" if col in ("value", "95 % interval", "model-form 95 %") else "left")
    for name, e in ident.evidence.items():
        table.add_row(name, EVIDENCE.get(name, ""), f"{e.value:.4g}" + (" (bound)" if e.at_bound else ""),
                      f"[{e.ci95[0]:.4g}, {e.ci95[1]:.4g}]", _interval(ident.model_form.get(name, e.ci95), 4), e.unit,
                      ident.method_of(name).method)
    console.print(table)


def _print_open(ident) -> None:
    from rich.table import Table

    table = Table(title="values the paper leaves open: does this archive determine them?")
    for col in ("value", "determined", "method", "why, or which runs would"):
        table.add_column(col)
    for name, v in ident.open.items():
        table.add_row(name, "yes" if v.determined else "no", v.method, " ".join(v.detail.split()))
    console.print(table)


def _print_runs(runs) -> None:
    from rich.table import Table

    table = Table(title="per-run efficiencies over the settled cycles (Eqs 39-42)")
    for col in ("run", "eta_m", "eta_cap", "eta_v", "P_in (W)", "P_cap (W)", "window (s)"):
        table.add_column(col, justify="left" if col == "run" else "right")
    for r in runs:
        table.add_row(r.run_id, f"{100 * r.eta_m:.2f} %", f"{100 * r.eta_cap:.2f} %", f"{100 * r.eta_v:.2f} %",
                      f"{r.mean_power_in_w:.1f}", f"{r.mean_power_captured_w:.1f}",
                      f"{r.window_s[0]:.1f}-{r.window_s[1]:.1f}")
    console.print(table)


def register(app: typer.Typer) -> None:
    app.command("identify")(identify_command)
