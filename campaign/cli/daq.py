"""`regen import` and `regen export`: runs in and out of the interchange form (daq/interchange.py).

Exit codes: 0 fine; 2 bad input (every problem listed, naming the file and the row or
field and the fix; nothing imported or exported).
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated, NoReturn

import typer

from campaign.cli.common import ExitCode, check_output_folder, fail, is_no_space, no_space_message


class ExportFormat(str, enum.Enum):
    csv = "csv"
    mf4 = "mf4"


def register(app: typer.Typer) -> None:
    app.command("import")(import_command)
    app.command("export")(export_command)


def fail_all(problems: list[str], what: str, code: ExitCode = ExitCode.BAD_INPUT) -> NoReturn:
    fail("\n".join(problems) + f"\nnothing {what}", code)


def import_command(
    source: Annotated[Path, typer.Argument(help="Folder of runs: NAME.csv (or NAME.mf4) + NAME.json each.")],
    out: Annotated[Path, typer.Option("--out", help="Archive folder to write the run files into (created if missing).")],
) -> None:
    """Convert runs recorded by other DAQ software into run files; all of them or none."""
    from daq.interchange import InterchangeError, import_runs
    from daq.runfile import RunFile

    check_output_folder(out)
    try:
        paths = import_runs(source, out)
    except InterchangeError as exc:
        fail_all(exc.problems, "imported")
    except OSError as exc:
        fail_all([no_space_message(exc) if is_no_space(exc) else f"{exc}"], "imported",
                 ExitCode.NO_SPACE if is_no_space(exc) else ExitCode.BAD_INPUT)
    for path in paths:
        run = RunFile(path)
        gaps = run.gaps()
        gap_note = f", {len(gaps)} gaps ({int(gaps['count'].sum())} missing samples)" if len(gaps) else ""
        typer.echo(f"imported {run.run_id}: {run.n_samples} samples at {run.sample_rate_hz:g} Hz{gap_note} -> {path}")


def export_command(
    source: Annotated[Path, typer.Argument(help="An archive folder (every complete run) or one run file.")],
    format: Annotated[ExportFormat, typer.Option("--format", help="csv: NAME.csv + NAME.json; mf4: ASAM MDF4 + NAME.json.")],
    out: Annotated[Path, typer.Option("--out", help="Folder to write into; existing files are never replaced.")],
) -> None:
    """Write runs in the interchange form, under their run ids."""
    from daq.interchange import InterchangeError, export_runs

    check_output_folder(out)
    try:
        written, skipped, damaged = export_runs(source, out, format.value)
    except InterchangeError as exc:
        fail_all(exc.problems, "exported")
    except OSError as exc:
        fail_all([no_space_message(exc) if is_no_space(exc) else f"{exc}"], "exported",
                 ExitCode.NO_SPACE if is_no_space(exc) else ExitCode.BAD_INPUT)
    for run in skipped:
        typer.echo(f"skipped {run.run_id}: {run.state} ({run.path})")
    for bad in damaged:
        typer.echo(f"skipped {bad.name}: damaged, not exported ({bad.reason})", err=True)
    for path in written:
        typer.echo(f"exported {path}")
