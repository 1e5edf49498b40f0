"""Archive glue for the watch replayed over recorded runs (`regen watch`, model/watch/):
every periodic hydraulic run of an archive read as a MeasuredRun
(campaign/analysis/diagnosis.py's reader) and watched cycle by cycle; the runs the watch
cannot judge are set aside with the reason."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from campaign.analysis.diagnosis import read_archive
from campaign.analysis.usable import Unusable
from model.parameters import ParameterSet
from model.progress import Progress, counted
from model.watch import RunWatch, Settings, TooShort, watch_run


@dataclass(frozen=True)
class ArchiveWatch:
    settings: Settings
    runs: dict[str, RunWatch] = field(repr=False)
    set_aside: tuple[Unusable, ...]

    def to_json(self) -> dict[str, Any]:
        s = self.settings
        return {
            "runs": {run_id: w.to_json() for run_id, w in self.runs.items()},
            "set_aside": [{"run_id": u.run_id, "path": u.path, "reason": u.reason} for u in self.set_aside],
            "settings": {"good_cycles": s.good_cycles, "warn_hours": s.warn_hours, "stop_hours": s.stop_hours,
                         "shift_noise": s.shift, "seed": s.seed},
            "warned": sorted(r for r, w in self.runs.items() if any(e.action == "warn" for e in w.events)),
            "stopped": sorted(r for r, w in self.runs.items() if w.stopped),
        }


def watch_archive(root: str | os.PathLike, params: ParameterSet, settings: Settings,
                  progress: Progress | None = None) -> ArchiveWatch:
    """The watch replayed over every run of the archive it can judge; progress counts the runs."""
    runs, aside = read_archive(root)
    watched: dict[str, RunWatch] = {}
    for run in counted(runs, len(runs), progress):
        if run.frequency_hz is None:
            aside.append(Unusable(run.run_id, "", "no excitation frequency: the watch compares whole cycles"))
            continue
        try:
            watched[run.run_id] = watch_run(params, run, settings)
        except TooShort as exc:
            aside.append(Unusable(run.run_id, "", str(exc)))
    return ArchiveWatch(settings, watched, tuple(aside))
