"""`regen status`: what is complete, incomplete, failed and pending in a campaign archive.

Exit codes: 0 fine; 2 an archive that is not one (the message names it and the fix).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from campaign.cli.common import check_output_file, console, fail, json_to_stdout, write_json

if TYPE_CHECKING:
    from rich.table import Table

    from campaign.execution.folder import CampaignFolder
    from campaign.execution.journal import RunRecord


STATE_STYLE = {"complete": "green", "damaged": "red", "incomplete": "yellow", "failed": "red", "running": "cyan",
               "pending": "dim"}


def status_command(
    archive: Annotated[Path, typer.Argument(help="A campaign archive folder (the --out of regen run).")],
    json_path: Annotated[
        Path | None, typer.Option("--json", metavar="FILE", help="Write runs with run_id, state and reason as JSON (- = stdout).")
    ] = None,
) -> None:
    """What is complete, incomplete, failed and still pending in a campaign archive, with reasons."""
    check_output_file(json_path, "--json")
    json_to_stdout(json_path)
    records = archive_records(archive)
    console.print(status_table(archive, records))
    console.print(", ".join(f"{n} {state}" for state, n in state_counts(records).items()))
    if json_path is not None:
        write_json(json_path, status_json(archive, records))


def archive_records(archive: Path) -> list[RunRecord]:
    """Every planned run of the archive with its state, from the journal."""
    from campaign.execution.folder import ArchiveError, open_folder
    from campaign.execution.journal import Journal, JournalError

    try:
        folder = open_folder(archive)
        return [verified(folder, r) for r in Journal(folder.journal_path).status(folder.planned_run_ids())]
    except (ArchiveError, JournalError) as exc:
        fail(str(exc))


def status_json(archive: Path, records: list[RunRecord]) -> dict:
    return {"archive": str(archive), "runs": [r.as_dict() for r in records], "counts": state_counts(records)}


def verified(folder: CampaignFolder, record: RunRecord) -> RunRecord:
    """A complete run whose file does not check out is damaged; --resume records it again."""
    problem = folder.run_file_problem(record.run_id) if record.state == "complete" else ""
    if not problem:
        return record
    return replace(record, state="damaged", reason=f"{problem}; regen run ... --resume records it again")


def state_counts(records: list[RunRecord]) -> dict[str, int]:
    return {state: n for state in STATE_STYLE if (n := sum(r.state == state for r in records))}


def status_table(archive: Path, records: list[RunRecord]) -> Table:
    from rich.table import Table
    from rich.text import Text

    table = Table(title=Text(str(archive)), title_justify="left")
    for header in ("run id", "state", "attempts", "finished", "reason"):
        table.add_column(header)
    for r in records:
        table.add_row(
            r.run_id,
            Text(r.state, style=STATE_STYLE[r.state]),
            str(r.attempts or ""),
            r.finished_at or "",
            Text(r.reason),
        )
    return table


def register(app: typer.Typer) -> None:
    app.command("status")(status_command)
