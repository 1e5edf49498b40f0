"""Archive glue for the diagnosis: run files in, model.comparison's MeasuredRun out (read
by campaign/analysis/measured_reader.py, as the validation report reads them).

Runs that cannot be predicted from their displacement are set aside with the reason: the
offline generator set-up (no hydraulics), runs that did not complete, and runs without a
displacement channel or an accumulator_l condition.
"""

from __future__ import annotations

import os

from campaign.analysis.measured_reader import measured_run
from campaign.analysis.usable import Unusable, damaged
from daq.archive import Archive, DamagedRun
from daq.runfile import RunFile, RunFileError
from model.comparison.measured_run import MeasuredRun
from model.progress import Progress, counted
from model.vocabulary import HYDRAULIC_KINDS


def read_archive(root: str | os.PathLike, progress: Progress | None = None) -> tuple[list[MeasuredRun], list[Unusable]]:
    """Every run of the archive the diagnosis can use, and those it cannot, with why;
    progress counts the run files."""
    used, aside = [], []
    archive = Archive(root)
    for run in counted(archive.scan(), len(archive.paths()), progress):
        if isinstance(run, DamagedRun):
            aside.append(damaged(run))
            continue
        reason = _unusable(run)
        if reason:
            aside.append(Unusable(run.run_id, str(run.path), reason))
            continue
        try:
            used.append(measured_run(run))
        except RunFileError as exc:
            aside.append(Unusable(run.run_id, str(run.path), f"damaged: {exc}"))
    return used, aside


def _unusable(run: RunFile) -> str | None:
    if run.state != "complete":
        return f"the run is {run.state}"
    if run.kind not in HYDRAULIC_KINDS:
        return f"{run.kind} runs do not drive the hydraulics"
    if "displacement_m" not in run.channel_names:
        return "no displacement_m channel to drive the model"
    if run.conditions.get("accumulator_l") is None:
        return "no accumulator_l condition"
    return None
