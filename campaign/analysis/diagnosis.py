"""Archive glue for the diagnosis: run files in, model/diagnosis's MeasuredRun out.

The diagnosis reads what a rig records and nothing else: time stamps, channels and the
run's conditions. A run file's parameter snapshot (the set a simulated rig ran with) is
never read. Runs that cannot be predicted from their displacement are set aside with the
reason: the offline generator set-up (no hydraulics), runs that did not complete, and runs
without a displacement channel.
"""

from __future__ import annotations

import math
import os

from campaign.analysis.usable import Unusable
from campaign.planning.runs import known
from daq.archive import Archive, DamagedRun
from daq.runfile import RunFile, RunFileError
from model.comparison.measured_run import HYDRAULIC_KINDS, MeasuredRun
from model.progress import Progress, counted


def read_archive(root: str | os.PathLike, progress: Progress | None = None) -> tuple[list[MeasuredRun], list[Unusable]]:
    """Every run of the archive the diagnosis can use, and those it cannot, with why;
    progress counts the run files."""
    used, aside = [], []
    archive = Archive(root)
    for run in counted(archive.scan(), len(archive.paths()), progress):
        if isinstance(run, DamagedRun):
            aside.append(Unusable(run.name, str(run.path), f"damaged: {run.reason}"))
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


def measured_run(run: RunFile) -> MeasuredRun:
    """One run file read into memory as the diagnosis sees it."""
    return MeasuredRun(
        run_id=_unique_id(run), kind=run.kind, time_s=run.time_s(),
        channels={name: run.channel(name) for name in run.channel_names},
        sample_rate_hz=run.sample_rate_hz,
        load_ohm=run.condition("load_ohm"), accumulator_l=known(run.condition("accumulator_l"), "accumulator_l"),
        frequency_hz=run.condition("frequency_hz"), amplitude_m=run.condition("amplitude_m"),
        quantisation={name: info.quantisation_step for name, info in run.channel_info.items()
                      if math.isfinite(info.quantisation_step)},
    )


def _unique_id(run: RunFile) -> str:
    return f"{run.campaign_id}/{run.run_id}" if run.campaign_id else run.run_id

