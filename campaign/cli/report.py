"""`regen report`: the validation report of an archive (issue 5; campaign/report/).

Exit codes: 0 written; 2 bad input (not a folder, a bad parameter file, an archive that
can be neither identified nor given parameters, nothing to compare), nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_folder, console, fail, json_to_stdout, write_json


def register(app: typer.Typer) -> None:
    app.command("report")(report_command)


def report_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files.")],
    out: Annotated[Path, typer.Option("--out", metavar="FOLDER",
                                      help="Folder for report.html, metrics.json and the figures (PNG).")],
    params: Annotated[Path | None, typer.Option(
        "--params", metavar="FILE.toml", help="Parameter set of the prediction (default: identified from the archive).")] = None,
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write what was written and the verdict as JSON (- = stdout).")] = None,
    acceptance: Annotated[Path | None, typer.Option(
        "--acceptance", metavar="FILE.toml",
        help="Acceptance criteria: NRMSE limits per channel (default: campaigns/acceptance.toml).")] = None,
) -> None:
    """Validation report: every run predicted from its measured displacement, figures as in the paper,
    and a verdict against the acceptance criteria."""
    from campaign.cli.progress import progress_bars
    from campaign.report import AcceptanceError, ReportError, write_report
    from model.parameters import ParameterError

    check_output_folder(out)
    json_to_stdout(json_out)
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")
    try:
        with progress_bars() as stages:
            written = write_report(archive, out, params, acceptance, stages)
    except (ReportError, ParameterError, AcceptanceError) as exc:
        fail(str(exc))
    for s in written.skipped:
        console.print(f"not compared {s.run_id}: {s.reason}", highlight=False, markup=False)
    console.print(f"{written.runs_compared} runs compared, {len(written.figures)} figures; "
                  f"{len(written.index)} runs in the run index", highlight=False)
    console.print(f"verdict: {written.verdict.sentence()}", highlight=False, markup=False)
    console.print(f"wrote {written.html}", highlight=False, markup=False)
    console.print(f"wrote {written.metrics} and the figures in {written.html.parent}", highlight=False, markup=False)
    if json_out is not None:
        write_json(json_out, {"archive": str(archive), "html": str(written.html), "metrics": str(written.metrics),
                              "figures": [str(f) for f in written.figures], "runs_compared": written.runs_compared,
                              "not_compared": [vars(s) for s in written.skipped],
                              "verdict": written.verdict.to_json(), "run_index": [r.to_json() for r in written.index]})
