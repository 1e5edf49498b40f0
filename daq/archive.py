"""An archive: a folder of run files, possibly nested (one sub-folder per campaign).

Listing reads only each file's metadata; samples are read when asked for, one run at a
time, so an archive larger than memory is processed run by run::

    archive = Archive("archives/paper-2016")
    archive.table()                                   # one row per run: ids, state, conditions
    for run in archive.runs():                        # lightweight RunFile handles
        p = run.channel("p_motor_pa", start_s=5.0)    # numpy, read now
        df = run.frame(["speed_rad_s", "voltage_v"])  # pandas, indexed by time_s

Run files are ``*.h5`` (complete) and ``*.h5.partial`` (incomplete or aborted, or still
being written: those are followed in SWMR read mode). ``runs()`` raises RunFileError on a
damaged file (truncated, random bytes); ``scan()`` lists it as a DamagedRun and goes on,
which is how the analyses name each damaged run and use the others. Hidden files and folders (names starting
with ".", such as an import's staging folder) and ``superseded/`` folders (interrupted
attempts a later attempt redid, campaign/execution/folder.py) are not part of the archive.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from daq.runfile import PARTIAL_SUFFIX, RunFile, RunFileError

SKIPPED_FOLDERS = ("superseded",)
RUN_SUFFIXES = (".h5", ".h5" + PARTIAL_SUFFIX)


@dataclass(frozen=True)
class DamagedRun:
    """A run file that cannot be read: its path and why."""

    path: Path
    reason: str

    @property
    def name(self) -> str:
        """The file's run id as its name gives it (the file itself cannot say)."""
        return self.path.name.split(".h5")[0]


class Archive:
    """A folder of run files."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"archive {self.root} is not a folder: give the folder that holds the run files")

    def __repr__(self) -> str:
        return f"Archive({str(self.root)!r})"

    def paths(self) -> list[Path]:
        """Every run file under the archive, sorted by path."""
        found = []
        for folder, subfolders, files in os.walk(self.root):
            subfolders[:] = [d for d in subfolders if not d.startswith(".") and d not in SKIPPED_FOLDERS]
            found += [Path(folder, f) for f in files if not f.startswith(".") and f.endswith(RUN_SUFFIXES)]
        return sorted(found)

    def runs(self) -> Iterator[RunFile]:
        """A handle on each run, opened one at a time."""
        for path in self.paths():
            yield RunFile(path)

    __iter__ = runs

    def scan(self) -> Iterator[RunFile | DamagedRun]:
        """A handle on each readable run, and a DamagedRun for each file that is not."""
        for path in self.paths():
            try:
                yield RunFile(path)
            except RunFileError as exc:
                yield DamagedRun(path, str(exc))

    def run(self, run_id: str, campaign_id: str | None = None) -> RunFile:
        """The one run with this id (and campaign id, when two campaigns share run ids)."""
        matches = [
            run for run in self.runs()
            if run.run_id == run_id and campaign_id in (None, run.campaign_id)
        ]
        if not matches:
            raise KeyError(f"archive {self.root} has no run {run_id!r}" + (f" in campaign {campaign_id!r}" if campaign_id else ""))
        if len(matches) > 1:
            paths = ", ".join(str(run.path) for run in matches)
            raise ValueError(f"run id {run_id!r} is in several files ({paths}): give campaign_id too")
        return matches[0]

    def table(self) -> pd.DataFrame:
        """One row per run: ids, kind, state, timing, gaps and one column per condition."""
        rows = [_row(run) for run in self.runs()]
        return pd.DataFrame(rows, columns=_columns(rows))


_FIXED_COLUMNS = [
    "run_id", "campaign_id", "kind", "state", "started_utc", "sample_rate_hz",
    "n_samples", "duration_s", "n_gaps", "missing_samples",
]


def _row(run: RunFile) -> dict[str, object]:
    gaps = run.gaps()
    return {
        "run_id": run.run_id,
        "campaign_id": run.campaign_id,
        "kind": run.kind,
        "state": run.state,
        "started_utc": run.started_utc,
        "sample_rate_hz": run.sample_rate_hz,
        "n_samples": run.n_samples,
        "duration_s": run.duration_s,
        "n_gaps": len(gaps),
        "missing_samples": int(gaps["count"].sum()),
        **run.conditions,
        "path": str(run.path),
    }


def _columns(rows: list[dict[str, object]]) -> list[str]:
    conditions = sorted({key for row in rows for key in row} - set(_FIXED_COLUMNS) - {"path"})
    return [*_FIXED_COLUMNS, *conditions, "path"]
