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
    2 width columns, each run vertically halfway to its neighbours' (no gaps on steep parts)."""
    rows, columns = 4 * height, 2 * width
    y = np.interp(np.linspace(0, len(values) - 1, columns), np.arange(len(values)), values)
    span = hi - lo if hi > lo else 1.0
    level = np.clip(np.round((hi - y) / span * (rows - 1)), 0, rows - 1).astype(int)
    before = (np.concatenate([level[:1], level[:-1]]) + level) // 2
    after = (np.concatenate([level[1:], level[-1:]]) + level) // 2
    low, high = np.minimum(level, np.minimum(before, after)), np.maximum(level, np.maximum(before, after))
    row = np.arange(rows)[:, None]
    return np.asarray((row >= low) & (row <= high))


def plot(curves: Sequence[tuple[np.ndarray, str]], width: int, height: int, both: str = "bold white") -> list[Text]:
    """Curves (values, rich style), on one common scale, as `height` lines of braille."""
    lo = min(float(np.min(v)) for v, _ in curves)
    hi = max(float(np.max(v)) for v, _ in curves)
    codes = np.array([cells(dots(v, width, height, lo, hi)) for v, _ in curves])
    chars = np.bitwise_or.reduce(codes, axis=0) | BLANK
    held = codes > 0
    owner = np.argmax(held, axis=0)
    styles = [""] + [style for _, style in curves] + [both]
    style_of = np.where(held.sum(axis=0) > 1, len(curves) + 1, np.where(held.any(axis=0), owner + 1, 0))
    return [runs("".join(map(chr, chars[r])), [styles[i] for i in style_of[r]]) for r in range(height)]


def runs(characters: str, styles: Sequence[str]) -> Text:
    """Characters with a style each, as a Text of one span per run of a style."""
    text, start = Text(), 0
    for i in range(1, len(characters) + 1):
        if i == len(characters) or styles[i] != styles[start]:
            text.append(characters[start:i], styles[start] or None)
            start = i
    return text


def cells(grid: np.ndarray) -> np.ndarray:
    """(height, width) braille bits of a (4 height, 2 width) grid of dots."""
    rows, columns = grid.shape
    blocks = grid.reshape(rows // 4, 4, columns // 2, 2)
    return np.asarray(np.sum(blocks * DOT_BITS[None, :, None, :], axis=(1, 3)))
