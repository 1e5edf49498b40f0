"""`regen import`: runs in the interchange form (daq/interchange.py) into run files.

Exit codes: 0 fine; 2 bad input (every problem listed, naming the file and the row or
field and the fix; nothing imported).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_folder, console, fail_all, fail_os_error, json_to_stdout, write_json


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
        fail_os_error(exc, "imported")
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


def register(app: typer.Typer) -> None:
    app.command("import")(import_command)
