"""The archive predicted run by run: each run read, predicted, reduced to its metrics and
its figure traces, and released before the next, so memory holds one run's samples."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from campaign.analysis.usable import Unusable, damaged
from campaign.report.run_comparison import compare_run
from campaign.report.run_table import run_metrics
from campaign.report.traces import RunTraces, run_traces
from daq.archive import Archive, DamagedRun
from daq.runfile import RunFileError
from model.parameters import ParameterSet
from model.progress import Progress, counted


@dataclass
class ArchiveComparison:
    metrics: list[dict] = field(default_factory=list)
    traces: list[RunTraces] = field(default_factory=list)
    skipped: list[Unusable] = field(default_factory=list)

    @property
    def metrics_by_run(self) -> dict[str, dict]:
        return {m["run_id"]: m for m in self.metrics}


def compare_archive(root: str | os.PathLike, params: ParameterSet, progress: Progress | None = None,
                    ) -> ArchiveComparison:
    """Every sine and open-circuit run predicted with params; the others listed as skipped
    (offline runs silently: Figs 8a/8b show them, the run index names them); progress
    counts the run files."""
    out = ArchiveComparison()
    archive = Archive(root)
    for run in counted(archive.scan(), len(archive.paths()), progress):
        if isinstance(run, DamagedRun):
            out.skipped.append(damaged(run))
            continue
        if run.kind == "offline_generator":
            continue
        try:
            comparison = compare_run(run, params)
        except RunFileError as exc:
            comparison = Unusable(run.run_id, str(run.path), f"damaged: {exc}")
        if isinstance(comparison, Unusable):
            out.skipped.append(comparison)
            continue
        out.metrics.append(run_metrics(comparison, params))
        out.traces.append(run_traces(comparison))
    return out
