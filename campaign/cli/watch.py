"""`regen watch`: the watch (issue 23, model/watch/) replayed over an archive's recorded
runs: each cycle predicted from its measured start, warnings and stops where the rig
departed from its own good cycles, the likely cause named.

Exit codes: 0 written (warnings and stops are results, not errors); 2 bad input (not a
folder, no run the watch can judge, a bad parameter file or setting), nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_file, console, fail, json_to_stdout, write_json


def register(app: typer.Typer) -> None:
    app.command("watch")(watch_command)


def watch_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files.")],
    json_out: Annotated[Path, typer.Option("--json", metavar="FILE", help="Write the events here (- = stdout).")],
    params: Annotated[Path | None, typer.Option(
        "--params", metavar="FILE.toml", help="Parameter set to predict with, e.g. regen identify's (default: the paper's).")] = None,
    good_cycles: Annotated[int, typer.Option(
        "--good-cycles", min=16, help="Each run's first whole cycles, taken as good: the reference.")] = 60,
    warn_hours: Annotated[float, typer.Option(
        "--warn-hours", help="Mean time between false warnings, hours of running.")] = 1.0,
    stop_hours: Annotated[float, typer.Option(
        "--stop-hours", help="Mean time between false stops, hours of running.")] = 10.0,
    seed: Annotated[int, typer.Option("--seed", help="The threshold bootstrap's seed.")] = 0,
) -> None:
    """Replay the watch over recorded runs: flag where each departed from its good cycles."""
    check_output_file(json_out, "--json")
    json_to_stdout(json_out)
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")

    from campaign.analysis.watch import watch_archive
    from campaign.cli.progress import progress_bars
    from model import load_parameters
    from model.parameters import ParameterError
    from model.watch import Settings

    try:
        settings = Settings(good_cycles=good_cycles, warn_hours=warn_hours, stop_hours=stop_hours, seed=seed)
    except ValueError as exc:
        fail(f"--good-cycles/--warn-hours/--stop-hours: {exc}")
    try:
        base = load_parameters(params)
    except ParameterError as exc:
        fail(f"--params {params}: {exc}")
    with progress_bars() as stages:
        result = watch_archive(archive, base, settings, stages("watching runs"))
    if not result.runs:
        reasons = "; ".join(f"{a.run_id}: {a.reason}" for a in result.set_aside) or "no run files"
        fail(f"archive {archive} has no run the watch can judge ({reasons})")
    for run_id, watched in result.runs.items():
        events = ", ".join(f"{e.action} at cycle {e.cycle} ({e.mechanism}, {e.channel}, onset {e.onset_cycle})"
                           for e in watched.events) or "nothing"
        console.print(f"{run_id}: {len(watched.steps)} cycles watched: {events}", markup=False)
    write_json(json_out, result.to_json())
