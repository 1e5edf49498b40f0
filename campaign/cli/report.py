"""`regen report`: the validation report of an archive (issue 5; campaign/report/).

Exit codes: 0 written; 2 bad input (not a folder, a bad parameter file, an archive that
can be neither identified nor given parameters, nothing to compare), nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_folder, console, fail


def register(app: typer.Typer) -> None:
    app.command("report")(report_command)


def report_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files.")],
    out: Annotated[Path, typer.Option("--out", help="Folder for report.html, metrics.json and the figures (PNG).")],
    params: Annotated[Path | None, typer.Option(
        "--params", help="Parameter set of the prediction (default: identified from the archive).")] = None,
) -> None:
    """Validation report: every run predicted from its measured displacement, figures as in the paper."""
    from campaign.report import ReportError, write_report
    from model.parameters import ParameterError

    check_output_folder(out)
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")
    try:
        with console.status("identifying, predicting every run, drawing..."):
            written = write_report(archive, out, params)
    except (ReportError, ParameterError) as exc:
        fail(str(exc))
    for s in written.skipped:
        console.print(f"not compared {s.run_id}: {s.reason}", highlight=False)
    console.print(f"{written.runs_compared} runs compared, {len(written.figures)} figures", highlight=False)
    console.print(f"wrote {written.html}", highlight=False)
    console.print(f"wrote {written.metrics} and the figures in {written.html.parent}", highlight=False)



