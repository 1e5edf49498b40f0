"""`regen import` and `regen export`: runs in and out of the interchange form (daq/interchange.py).

Exit codes: 0 fine; 2 bad input (every problem listed, naming the file and the row or
field and the fix; nothing imported or exported).
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated, NoReturn

import typer

from campaign.cli.common import (
    ExitCode,
    check_output_folder,
    console,
    fail,
    is_no_space,
    json_to_stdout,
    no_space_message,
    write_json,
)


class ExportFormat(enum.StrEnum):
    csv = "csv"
    mf4 = "mf4"


def register(app: typer.Typer) -> None:
    app.command("import")(import_command)
    app.command("export")(export_command)


def fail_all(problems: list[str], what: str, code: ExitCode = ExitCode.BAD_INPUT) -> NoReturn:
    fail("\n".join(problems) + f"\nnothing {what}", code)


def import_command(
    source: Annotated[Path, typer.Argument(help="Folder of runs: NAME.csv (or NAME.mf4) + NAME.json each.")],
    out: Annotated[Path, typer.Option("--out", metavar="ARCHIVE",
                                      help="Archive folder to write the run files into (created if missing).")],
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write the imported runs (run_id, path, samples, gaps) as JSON (- = stdout).")] = None,
    keep_unterminated_row: Annotated[bool, typer.Option(
        "--keep-unterminated-row", help="Keep a CSV's last row even where the file does not end with a line end "
        "(by default that row, possibly cut mid-number by an interrupted copy, is left out and named).")] = False,
) -> None:
    """Convert runs recorded by other DAQ software into run files; all of them or none."""
    from daq.interchange import InterchangeError, import_runs
    from daq.runfile import RunFile

    check_output_folder(out)
    json_to_stdout(json_out)
    try:
        result = import_runs(source, out, keep_unterminated=keep_unterminated_row)
    except InterchangeError as exc:
        fail_all(exc.problems, "imported")
    except OSError as exc:
        fail_all([no_space_message(exc) if is_no_space(exc) else f"{exc}"], "imported",
                 ExitCode.NO_SPACE if is_no_space(exc) else ExitCode.BAD_INPUT)
    for sentence in result.left_out:
        typer.echo(f"warning: {sentence}", err=True)
    imported = []
    for path in result.paths:
        run = RunFile(path)
        gaps = run.gaps()
        missing = int(gaps["count"].sum())
        gap_note = f", {len(gaps)} gaps ({missing} missing samples)" if len(gaps) else ""
        console.print(f"imported {run.run_id}: {run.n_samples} samples at {run.sample_rate_hz:g} Hz{gap_note} -> {path}",
                      markup=False)
        imported.append({"run_id": run.run_id, "path": str(path), "n_samples": run.n_samples,
                         "sample_rate_hz": run.sample_rate_hz, "n_gaps": len(gaps), "missing_samples": missing})
    if json_out is not None:
        write_json(json_out, {"source": str(source), "archive": str(out), "imported": imported,
                              "left_out": result.left_out})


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
        fail_all([no_space_message(exc) if is_no_space(exc) else f"{exc}"], "exported",
                 ExitCode.NO_SPACE if is_no_space(exc) else ExitCode.BAD_INPUT)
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
