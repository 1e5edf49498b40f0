"""Progress bars for the long commands (identify, report, diagnose): one bar per stage of
the work, with the count done, the time elapsed and the time remaining. The work reports
through model.progress's plain callables; this draws them. The bars go to the console,
so on stderr when ``--json -`` gives stdout to the JSON document."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from campaign.cli.common import console

if TYPE_CHECKING:
    from model.progress import Progress, Stages


@contextmanager
def progress_bars() -> Iterator[Stages]:
    """Stages drawn as rich progress bars while the block runs."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TaskID,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as Bars

    bars = Bars(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("elapsed"),
                TimeElapsedColumn(), TextColumn("remaining"), TimeRemainingColumn(), console=console)
    tasks: dict[str, TaskID] = {}

    def stages(description: str) -> Progress:
        def update(done: int, total: int) -> None:
            if description not in tasks:
                tasks[description] = bars.add_task(description, total=total)
            bars.update(tasks[description], completed=done, total=total)
        return update

    with bars:
        yield stages
