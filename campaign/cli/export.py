"""`regen export`: run files out in the interchange form (daq/interchange.py).

Exit codes: 0 fine; 2 bad input (every problem listed, naming the file and the row or
field and the fix; nothing exported).
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_folder, console, fail_all, fail_os_error, json_to_stdout, write_json


class ExportFormat(enum.StrEnum):
    csv = "csv"
    mf4 = "mf4"


def export_command(
    source: Annotated[Path, typer.Argument(help="An archive folder (every complete run) or one run file.")],
    format: Annotated[ExportFormat, typer.Option("--format", help="csv: NAME.csv + NAME.json; mf4: ASAM MDF4 + NAME.json.")],
    out: Annotated[Path, typer.Option("--out", metavar="FOLDER",
                                      help="Folder to write into; existing files are never replaced.")],
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write the files exported and the runs skipped as JSON (- = stdout).")] = None,
) -> None:
    """Write runs in the interchange form, under their run ids."""
    from daq.interchange import InterchangeError, export_runs

    check_output_folder(out)
    json_to_stdout(json_out)
    try:
        written, skipped, damaged = export_runs(source, out, format.value)
    except InterchangeError as exc:
        fail_all(exc.problems, "exported")
    except OSError as exc:
        fail_os_error(exc, "exported")
    for run in skipped:
        console.print(f"skipped {run.run_id}: {run.state} ({run.path})", markup=False)
    for bad in damaged:
        typer.echo(f"skipped {bad.name}: damaged, not exported ({bad.reason})", err=True)
    for path in written:
        console.print(f"exported {path}", markup=False)
    if json_out is not None:
        write_json(json_out, {"source": str(source), "format": format.value, "exported": [str(p) for p in written],
                              "skipped": [{"run_id": r.run_id, "state": r.state, "path": str(r.path)} for r in skipped],
                              "damaged": [{"path": str(d.path), "reason": d.reason} for d in damaged]})


def register(app: typer.Typer) -> None:
    app.command("export")(export_command)
