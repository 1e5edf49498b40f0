"""Curves drawn in braille characters for the terminal: each character a cell of 2 x 4
dots, so a plot `width` characters wide and `height` high has 2 width x 4 height dots.
Several curves share one plot; a cell is coloured by the curve whose dots it holds, or
by `both` when it holds dots of more than one (the measured and predicted cycle of the
live view, campaign/report/live_view.py, where they overlap)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rich.text import Text

BLANK = 0x2800
DOT_BITS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]])
"""The bit of the dot in row r (0 at the top) and column c of a braille cell (Unicode's order)."""


def dots(values: np.ndarray, width: int, height: int, lo: float, hi: float) -> np.ndarray:
    """(4 height, 2 width) booleans: the curve's dots, one column per sample resampled to
    2 width columns, each joined to the next by a vertical run (no gaps on steep parts)."""
    rows, columns = 4 * height, 2 * width
    y = np.interp(np.linspace(0, len(values) - 1, columns), np.arange(len(values)), values)
    span = hi - lo if hi > lo else 1.0
    level = np.clip(np.round((hi - y) / span * (rows - 1)), 0, rows - 1).astype(int)
    grid = np.zeros((rows, columns), dtype=bool)
    for c in range(columns):
        a, b = level[c], level[min(c + 1, columns - 1)]
        middle = (a + b) // 2 if c + 1 < columns else a
        grid[min(a, middle):max(a, middle) + 1, c] = True
        if c + 1 < columns:
            grid[min(b, middle):max(b, middle) + 1, c + 1] = True
    return grid


def plot(curves: Sequence[tuple[np.ndarray, str]], width: int, height: int, both: str = "bold white") -> list[Text]:
    """Curves (values, rich style), on one common scale, as `height` lines of braille."""
    lo = min(float(np.min(v)) for v, _ in curves)
    hi = max(float(np.max(v)) for v, _ in curves)
    codes = [cells(dots(v, width, height, lo, hi)) for v, _ in curves]
    lines = []
    for r in range(height):
        line = Text()
        for c in range(width):
            owners = [i for i, code in enumerate(codes) if code[r, c]]
            style = curves[owners[0]][1] if len(owners) == 1 else (both if owners else "")
            line.append(chr(BLANK | int(np.bitwise_or.reduce([code[r, c] for code in codes]))), style)
        lines.append(line)
    return lines


def cells(grid: np.ndarray) -> np.ndarray:
    """(height, width) braille bits of a (4 height, 2 width) grid of dots."""
    rows, columns = grid.shape
    blocks = grid.reshape(rows // 4, 4, columns // 2, 2)
    return np.asarray(np.sum(blocks * DOT_BITS[None, :, None, :], axis=(1, 3)))
