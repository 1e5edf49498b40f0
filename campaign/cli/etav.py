"""`regen etav`: volumetric efficiency per run, measured as in Fig 18 and predicted (Fig 19).

Exit codes: 0 fine; 2 bad input (an archive that lacks the runs a method needs: the
message says which runs to add; a bad parameter file), nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_file, console, fail, json_to_stdout, parameters_from_cli, write_json


def etav_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files.")],
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write per-run and per-accumulator eta_v as JSON (- = stdout).")] = None,
    params: Annotated[Path | None, typer.Option(
        "--params", metavar="FILE.toml", help="Parameter set of the prediction (e.g. one regen identify wrote).")] = None,
) -> None:
    """Volumetric efficiency per run, measured as in Fig 18 and predicted, by accumulator (Fig 19)."""
    from rich.table import Table

    from campaign.analysis.identification import etav_archive

    check_output_file(json_out, "--json")
    json_to_stdout(json_out)
    parameter_set = parameters_from_cli(params, [])
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")
    with console.status("reading runs and predicting..."):
        rows, groups, skipped = etav_archive(archive, parameter_set)
    if not rows:
        fail(f"archive {archive} has no sine or open-circuit runs with displacement_m and speed_rad_s: "
             "add sine runs (e.g. 1 Hz/25 mm at 20 ohm at each accumulator capacity, as in Fig 19)"
             + skipped_lines(skipped))
    table = Table(title=f"volumetric efficiency (Fig 18), predicted with {parameter_set.name}")
    for col in ("run", "kind", "conditions", "accumulator (L)", "measured", "predicted", "difference"):
        table.add_column(col, justify="left" if col in ("run", "kind", "conditions") else "right")
    for r in rows:
        load = "open" if r["load_ohm"] is None else f"{r['load_ohm']:g} ohm"
        table.add_row(r["run_id"], r["kind"], f"{r['frequency_hz']:g} Hz, {1e3 * r['amplitude_m']:g} mm, {load}",
                      f"{r['accumulator_l']:g}", f"{100 * r['eta_v_measured']:.2f} %",
                      f"{100 * r['eta_v_predicted']:.2f} %",
                      f"{100 * (r['eta_v_measured'] - r['eta_v_predicted']):+.2f} pp")
    console.print(table)
    by_acc = Table(title="by accumulator capacity (Fig 19)")
    for col in ("accumulator (L)", "runs", "measured", "predicted"):
        by_acc.add_column(col, justify="right")
    for g in groups:
        by_acc.add_row(f"{g['accumulator_l']:g}", str(g["runs"]), f"{100 * g['eta_v_measured']:.2f} %",
                       f"{100 * g['eta_v_predicted']:.2f} %")
    console.print(by_acc)
    for s in skipped:
        console.print(f"skipped {s.run_id}: {s.reason}", highlight=False)
    if json_out is not None:
        write_json(json_out, {"archive": str(archive), "parameters": parameter_set.name, "runs": rows,
                              "by_accumulator": groups, "skipped": [vars(s) for s in skipped]})


def skipped_lines(skipped) -> str:
    """The runs left out, one line each with the reason, for an error message."""
    return "".join(f"\n  skipped {s.run_id}: {s.reason}" for s in skipped)


def register(app: typer.Typer) -> None:
    app.command("etav")(etav_command)
