"""Which runs of an archive an analysis can use, and why it cannot use the others.

One type for every analysis (identification, the Fig 18 pipeline, the validation report,
the diagnosis): a run left out is never dropped silently, it is an `Unusable` with the
reason an engineer can act on.
"""

from __future__ import annotations

from dataclasses import dataclass

from daq.archive import DamagedRun


@dataclass(frozen=True)
class Unusable:
    """A run an analysis leaves out: its id, its file (when known) and why."""

    run_id: str
    path: str
    reason: str


def damaged(run: DamagedRun) -> Unusable:
    """A run file an analysis cannot read, named with what is wrong with it."""
    return Unusable(run.name, str(run.path), f"damaged: {run.reason}")
