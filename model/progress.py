"""Progress of long work, for whoever runs it to show: plain callables, so that model/ and
campaign/ need no terminal library (the CLI draws them as rich progress bars).

    progress(done, total)            # Progress: after each piece (a run read, a run
                                     # predicted, a candidate model fitted)
    stages("predicting runs")(3, 10) # Stages: one Progress per named stage of the work

``total`` may grow while the work runs, when more work becomes known (the diagnosis's
next round of candidates is known only once a round has accepted a cause).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")

Progress = Callable[[int, int], None]
"""Called with (pieces done, pieces known) after each piece of work."""
Stages = Callable[[str], Progress]
"""Given a stage's description, the Progress of that stage."""


def counted(items: Iterable[T], total: int, progress: Progress | None) -> Iterator[T]:
    """items one by one; each counted as done when the caller asks for the next one."""
    if progress is not None:
        progress(0, total)
    for done, item in enumerate(items, 1):
        yield item
        if progress is not None:
            progress(done, total)


class Steps:
    """A known number of steps, reported as each is done (the first report: none done)."""

    def __init__(self, total: int, progress: Progress | None):
        self.total, self.count, self._progress = total, 0, progress
        self._report()

    def done(self) -> None:
        self.count += 1
        self._report()

    def _report(self) -> None:
        if self._progress is not None:
            self._progress(self.count, self.total)


def stage(stages: Stages | None, description: str) -> Progress | None:
    """The Progress of one stage, or None when nobody watches."""
    return None if stages is None else stages(description)
