"""The one NRMSE shading of both reports (report.html and diagnosis.html): a fixed scale
for reading a table at a glance, the same on every page whatever the archive.

NRMSE below GOOD green, below FAIR amber, from FAIR on red. The scale says how close a
prediction is, not whether it is accepted: that is the validation report's verdict,
against the limits of its acceptance file (campaign/report/acceptance.py).
"""

from __future__ import annotations

from campaign.report.html import Cell

GOOD, FAIR = 0.05, 0.15
SHADING_RULE = (f"Shading (the same on every regen report): NRMSE below {GOOD:g} green, below {FAIR:g} amber, "
                f"{FAIR:g} or more red. NRMSE = RMS(measured − predicted) / (max − min of measured): "
                "0 is a perfect prediction, one right on average that misses the ripple scores about 0.3.")


def shade(nrmse: float) -> str:
    """The cell class of an NRMSE: 'good', 'fair' or 'poor'."""
    return "good" if nrmse < GOOD else "fair" if nrmse < FAIR else "poor"


def nrmse_cell(nrmse: float | None, digits: int = 3, mark: str = "") -> Cell:
    """An NRMSE shaded on the scale, with an optional mark after it; — when there is none.
    A value too small for the digits keeps two significant ones (never a bare 0.000)."""
    if nrmse is None:
        return Cell("—")
    text = f"{nrmse:.{digits}f}" if nrmse == 0 or abs(nrmse) >= 10 ** -digits else f"{nrmse:.2g}"
    return Cell(f"{text}{mark}", shade(nrmse))
