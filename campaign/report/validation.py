"""`regen report` as a function: identify the archive, predict every run, write
DIR/report.html (self-contained), DIR/<figure>.png and DIR/metrics.json.

Everything that can fail on bad input (the parameter file, an archive that can neither be
identified nor has a parameter file, an archive with nothing to compare) fails before
the first file is written; each file is then written whole or not at all."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from campaign.analysis.identification import (
    ArchiveIdentification,
    identification_json,
    identified_parameters,
    identify_archive,
)
from campaign.analysis.usable import Unusable
from campaign.report import sections
from campaign.report.acceptance import Verdict, judge, load_acceptance
from campaign.report.archive_comparison import ArchiveComparison, compare_archive
from campaign.report.html import Section, document
from campaign.report.plotting import ReportFigure
from campaign.report.run_comparison import COMPARISON_RATE_HZ
from campaign.report.run_index import IndexedRun, run_index
from daq.atomic import write_atomic, write_json_atomic
from model import load_parameters
from model.comparison.start import LEAD_IN_CYCLES
from model.identification import IdentificationError
from model.parameters import ParameterSet
from model.progress import Progress, Stages, counted, stage

HTML_NAME = "report.html"
METRICS_NAME = "metrics.json"
NRMSE_DEFINITION = ("sqrt(mean((measured - predicted)^2)) / (max(measured) - min(measured)) per channel over the "
                    "run's settled whole cycles; null where the measured range is below 0.1 % of the sensor's "
                    "full scale")


PREDICTING, DRAWING = "predicting runs", "drawing figures and tables"
"""The report's own stages (identify_archive's come first)."""


class ReportError(ValueError):
    """The archive cannot be reported on; the message says what to add or give."""


@dataclass(frozen=True)
class WrittenReport:
    html: Path
    metrics: Path
    figures: list[Path]
    runs_compared: int
    skipped: list[Unusable]
    verdict: Verdict
    index: list[IndexedRun]


def write_report(archive: str | os.PathLike, out: str | os.PathLike, params_file: Path | None = None,
                 acceptance_file: Path | None = None, stages: Stages | None = None) -> WrittenReport:
    """The report of archive into out, judged against acceptance_file (default
    campaigns/acceptance.toml); stages shows the runs read, identified, predicted and the
    sections drawn."""
    acceptance = load_acceptance(acceptance_file, sections.CHANNEL_HEADINGS)
    base = load_parameters(params_file)
    result, problem = _identified(archive, base, stages)
    if params_file is not None:
        params = base
    elif result is None:
        raise ReportError(f"archive {archive} cannot identify the parameters the prediction needs:\n{problem}\n"
                          "add those runs, or give a parameter set with --params")
    else:
        params = identified_parameters(base, result)
    comparison = compare_archive(archive, params, stage(stages, PREDICTING))
    if not comparison.metrics:
        reasons = "; ".join(f"{s.run_id}: {s.reason}" for s in comparison.skipped) or "it holds no such runs"
        raise ReportError(f"archive {archive} has no complete sine or open-circuit run to compare ({reasons})")
    origin = (f"the parameter file {params_file}" if params_file is not None
              else f"the parameters identified from this archive (base: {base.name})")
    skipped = _skipped(comparison, result)
    verdict = judge(acceptance, comparison.metrics)
    index = run_index(archive, {m["run_id"] for m in comparison.metrics}, verdict, result, skipped)
    body = _sections(result, problem, base, comparison, skipped, origin, verdict, index, stage(stages, DRAWING))
    figures = [b for s in body for b in s.blocks if isinstance(b, ReportFigure)]
    title = f"Validation report: {_campaign_name(archive)}"
    html = document(title, "Model of Wang, Gu, Cattley & Ball (Energies 2016, 9, 386) against the runs of the "
                    "archive, figure by figure as in the paper's Sections 4 and 5.",
                    _meta(archive, origin, verdict), body)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_atomic(out / f"{f.name}.png", f.png) for f in figures]
    metrics_path = out / METRICS_NAME
    write_json_atomic(metrics_path, _metrics_json(archive, params, origin, comparison, result, problem, skipped, figures,
                                                  verdict, index))
    html_path = write_atomic(out / HTML_NAME, html)
    return WrittenReport(html_path, metrics_path, paths, len(comparison.metrics), skipped, verdict, index)


def _campaign_name(archive) -> str:
    """The campaign the archive's runs belong to (their campaign_id); the folder's name if none say."""
    from daq.archive import Archive
    from daq.runfile import RunFile

    names = sorted({run.campaign_id for run in Archive(archive).scan() if isinstance(run, RunFile) and run.campaign_id})
    return ", ".join(names) if names else Path(archive).name


def _identified(archive, base: ParameterSet, stages: Stages | None) -> tuple[ArchiveIdentification | None, str]:
    try:
        return identify_archive(archive, base, stages), ""
    except IdentificationError as exc:
        return None, str(exc)


def _skipped(comparison: ArchiveComparison, result: ArchiveIdentification | None) -> list[Unusable]:
    """Runs the prediction left out, then runs only the identification left out."""
    listed = {s.run_id for s in comparison.skipped}
    compared = {m["run_id"] for m in comparison.metrics}
    later = [s for s in (result.skipped if result else []) if s.run_id not in listed | compared]
    return [*comparison.skipped, *later]


def _sections(result, problem: str, base: ParameterSet, comparison: ArchiveComparison, skipped: list[Unusable],
              origin: str, verdict: Verdict, index: list[IndexedRun], progress: Progress | None) -> list[Section]:
    """The page's sections, each drawn in turn (the figures take most of the time)."""
    parts: list[Callable[[], Section | list[Section]]] = [
        lambda: sections.summary_section(comparison, skipped, verdict, len(index)),
        lambda: sections.verdict_section(verdict),
        lambda: sections.method_section(origin),
        lambda: sections.identification_section(result, problem, base),
        lambda: sections.over_time_sections(comparison),
        lambda: sections.accumulator_section(comparison),
        lambda: sections.run_tables_section(comparison, verdict, index),
        lambda: sections.skipped_section(skipped),
        lambda: sections.run_index_section(index),
    ]
    body: list[Section] = []
    for part in counted(parts, len(parts), progress):
        drawn = part()
        body += drawn if isinstance(drawn, list) else [drawn]
    return body


def _meta(archive, origin: str, verdict: Verdict) -> list[tuple[str, str]]:
    return [
        ("verdict", verdict.sentence()),
        ("archive", str(Path(archive).resolve())),
        ("generated", datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")),
        ("prediction", origin),
        ("files", f"{HTML_NAME} (this page), {METRICS_NAME}, one PNG per figure, in the same folder"),
    ]


def _metrics_json(archive, params: ParameterSet, origin: str, comparison: ArchiveComparison,
                  result: ArchiveIdentification | None, problem: str, skipped: list[Unusable],
                  figures: list[ReportFigure], verdict: Verdict, index: list[IndexedRun]) -> dict:
    return {
        "archive": str(archive),
        "parameters": {"name": params.name, "origin": origin},
        "nrmse_definition": NRMSE_DEFINITION,
        "comparison": {"rate_hz_max": COMPARISON_RATE_HZ, "lead_in_cycles": LEAD_IN_CYCLES,
                       "window": "settled whole cycles (model.comparison.window, Start.SETTLED)"},
        "verdict": verdict.to_json(),
        "runs": comparison.metrics,
        "run_index": [r.to_json() for r in index],
        "skipped": [vars(s) for s in skipped],
        "identification": identification_json(result) if result else {"error": problem},
        "figures": [f"{f.name}.png" for f in figures],
    }
