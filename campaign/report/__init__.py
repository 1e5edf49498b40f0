"""`regen report`: the validation report of an archive (issue 5), one self-contained HTML
file with its figures as PNG and its metrics as JSON. write.py puts it together from
prediction (a run predicted from its measured displacement), metrics (the per-run
numbers), traces and selection (what each figure shows), the figures, sections (the
text) and html (the page)."""

from campaign.report.acceptance import AcceptanceError
from campaign.report.validation import ReportError, WrittenReport, write_report

__all__ = ["AcceptanceError", "ReportError", "WrittenReport", "write_report"]
