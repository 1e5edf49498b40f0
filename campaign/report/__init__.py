"""`regen report`: the validation report of an archive (issue 5), one self-contained HTML
file with its figures as PNG and its metrics as JSON. validation.py puts it together from
run_comparison (a run through model/comparison, settled from rest), archive_comparison
(every run, one at a time), run_table (the per-run numbers), traces and figure_runs (what
each figure shows), the figures, sections (the text) and html (the page)."""

from campaign.report.acceptance import AcceptanceError
from campaign.report.validation import ReportError, WrittenReport, write_report

__all__ = ["AcceptanceError", "ReportError", "WrittenReport", "write_report"]
