"""The report's figure conventions: one look for every figure, measured drawn solid and
predicted dashed, condition labels, and a figure rendered once to PNG bytes."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from model.vocabulary import axis_label, unit_of  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.typing import HashableList

DPI = 110
COLOURS = ("#1f4e79", "#c0504d", "#4f8a3c", "#8064a2", "#d08a1a", "#2c9fa8", "#7f7f7f", "#b5487a")
MEASURED = {"linestyle": "-", "linewidth": 1.4}
PREDICTED = {"linestyle": "--", "linewidth": 1.4}
STYLE: dict[Any, Any] = {
    "font.size": 9, "axes.titlesize": 9.5, "axes.labelsize": 9, "legend.fontsize": 8,
    "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
}


@dataclass(frozen=True)
class ReportFigure:
    """name: the PNG's file stem; paper: the figure it mirrors; caption: HTML-safe text."""

    name: str
    title: str
    paper: str
    caption: str
    png: bytes = field(repr=False)


def new_figure(rows: int, cols: int, width_in: float = 9.0, row_height_in: float = 2.6):
    plt.rcParams.update(STYLE)
    fig, axes = plt.subplots(rows, cols, figsize=(width_in, row_height_in * rows), squeeze=False,
                             layout="constrained")
    return fig, axes


def new_mosaic(layout: list[HashableList[str]], width_in: float = 9.0, row_height_in: float = 2.6):
    """Panels named as in matplotlib's subplot_mosaic (a name repeated spans cells)."""
    plt.rcParams.update(STYLE)
    fig = plt.figure(figsize=(width_in, row_height_in * len(layout)), layout="constrained")
    return fig, fig.subplot_mosaic(layout)


def legend_below(fig, ax, ncols: int = 4) -> None:
    """One legend for the figure, under its panels, from the handles of ax."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols)


def rendered(fig, name: str, title: str, paper: str, caption: str) -> ReportFigure:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    plt.close(fig)
    return ReportFigure(name, title, paper, caption, buffer.getvalue())


def scaled(channel: str, values):
    """A channel's SI values in its display unit (model/vocabulary.py)."""
    return values * unit_of(channel).per_si


def label(channel: str) -> str:
    """A channel's axis label with its display unit: ``motor inlet pressure (bar)``."""
    return axis_label(channel)


def conditions_label(conditions: dict, *, load: bool = True, accumulator: bool = True) -> str:
    """'1 Hz, 25 mm, 20 ohm, 0.32 L' (what the run's conditions give)."""
    parts = []
    if conditions.get("frequency_hz"):
        parts.append(f"{conditions['frequency_hz']:g} Hz")
    if conditions.get("amplitude_m"):
        parts.append(f"{1e3 * conditions['amplitude_m']:g} mm")
    if load:
        parts.append(f"{conditions['load_ohm']:g} Ω" if conditions.get("load_ohm") else "open circuit")
    if accumulator and conditions.get("accumulator_l"):
        parts.append(f"{conditions['accumulator_l']:g} L")
    return ", ".join(parts)


def decimals_for(ci95: tuple[float, float]) -> int:
    """Decimals that show an interval's width with two digits."""
    width = abs(ci95[1] - ci95[0])
    return min(12, max(0, 1 - math.floor(math.log10(width)))) if width > 0 else 6


def estimate_text(value: float, ci95: tuple[float, float], unit: str) -> str:
    """'0.92560 V·s/rad (95 % CI 0.92559 to 0.92561)'."""
    d = decimals_for(ci95)
    return f"{value:.{d}f} {unit_text(unit)} (95 % CI {ci95[0]:.{d}f} to {ci95[1]:.{d}f})"


def unit_text(unit: str) -> str:
    """A parameter file's unit for reading: N*m*s/rad as N·m·s/rad, kg*m2 as kg·m²."""
    return unit.replace("*", "·").replace("m2", "m²")


def panel_letter(i: int) -> str:
    return f"({chr(ord('a') + i)})"
