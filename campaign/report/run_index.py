"""The validation report's run index: every run file of the archive, numbered in the
archive's order (sorted by path), with what the report did with it: which estimates
the identification took from it, whether it was compared and its verdict, or why it was
left out. The offline runs are listed too: the identification uses them (Figs 7-8),
the comparison over time does not (they have no shock absorber)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

from campaign.analysis.identification import ArchiveIdentification
from campaign.analysis.usable import Unusable
from campaign.report.acceptance import Verdict
from campaign.report.plotting import conditions_label
from daq.archive import Archive, DamagedRun


@dataclass(frozen=True)
class IndexedRun:
    number: int
    run_id: str
    kind: str
    conditions: str
    file: str
    """The file's path within the archive."""
    identification: str
    """The estimates the identification took from the run ('' if none)."""
    comparison: str
    """'pass', 'fail: <channels>', 'compared, not judged', or why it was not compared."""

    def to_json(self) -> dict:
        return asdict(self)


def run_index(root: str | os.PathLike, compared: set[str], verdict: Verdict, result: ArchiveIdentification | None,
              left_out: list[Unusable]) -> list[IndexedRun]:
    """One row per run file of the archive at root."""
    uses = _identification_uses(result)
    reasons = {u.run_id: u.reason for u in left_out}
    verdicts = verdict.by_run()
    rows = []
    for number, run in enumerate(Archive(root).scan(), 1):
        if isinstance(run, DamagedRun):
            rows.append(IndexedRun(number, run.name, "?", "", _relative(run.path, root), "",
                                   f"not compared: damaged: {run.reason}"))
            continue
        rows.append(IndexedRun(number, run.run_id, run.kind, _conditions(run.kind, run.conditions),
                               _relative(run.path, root), "; ".join(uses.get(run.run_id, [])),
                               _comparison(run.run_id, run.kind, compared, verdicts, reasons)))
    return rows


def _identification_uses(result: ArchiveIdentification | None) -> dict[str, list[str]]:
    uses: dict[str, list[str]] = {}
    if result is None:
        return uses
    offline = result.identification.offline
    for fit in result.identification.fits.values():
        label = ("offline " if fit is offline else "") + ", ".join(fit.estimates)
        for run_id in fit.runs_used:
            uses.setdefault(run_id, []).append(label)
    return uses


def _comparison(run_id: str, kind: str, compared: set[str], verdicts: dict, reasons: dict[str, str]) -> str:
    if run_id in compared:
        v = verdicts.get(run_id)
        if v is None or v.verdict is None:
            return "compared, not judged (no channel with a limit)"
        return v.verdict if not v.failed else f"{v.verdict}: {', '.join(v.failed)}"
    if run_id in reasons:
        return f"not compared: {reasons[run_id]}"
    if kind == "offline_generator":
        return "not compared over time: an offline run has no shock absorber (its means enter Figs 7-8)"
    return "not compared"


def _conditions(kind: str, conditions: dict) -> str:
    if kind == "offline_generator":
        rpm = conditions.get("drive_speed_rpm")
        load = conditions.get("load_ohm")
        return ", ".join(p for p in (f"{rpm:g} rpm" if rpm else "", f"{load:g} Ω" if load else "open circuit") if p)
    return conditions_label(conditions)


def _relative(path: Path, root: str | os.PathLike) -> str:
    try:
        return str(Path(path).relative_to(root))
    except ValueError:
        return str(path)
