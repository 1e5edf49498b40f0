"""A measured run cut into its excitation cycles, each predicted on its own: from the
measured state at the cycle's start, driven by the measured displacement, with the
comparison's own preparation and prediction (model/comparison/grid.py, prediction.py) on
the cycle's slice of the run.

A cycle's slice runs ``MARGIN_S`` either side of the cycle: the comparison leaves out that
much at each end (the zero-phase filter that differentiates the displacement is least
accurate there), so its compared samples are the cycle's. The prediction starts from the
state measured at the slice's first sample, one margin before the cycle. A cycle with
fewer than ``MIN_COVERAGE`` of its samples compared (lost frames, NaN) is skipped.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from model.comparison.grid import DEFAULT_EDGE_S, PreparedRun, prepare
from model.comparison.measured_run import MeasuredRun
from model.comparison.prediction import predict
from model.parameters import ParameterSet
from model.watch.features import HARMONICS, features

MARGIN_S = DEFAULT_EDGE_S
COMPARE_RATE_HZ = 1000.0
MIN_COVERAGE = 0.8
"""A cycle is judged when at least this share of its compared samples is there."""


@dataclass(frozen=True)
class Cycle:
    """One excitation cycle's comparison: its residual's features and what they came from."""

    index: int
    """Whole cycles from the run's first one (0)."""
    start_s: float
    """The cycle's start on the run's clock (s)."""
    features: np.ndarray = field(repr=False)
    prepared: PreparedRun = field(repr=False)
    predicted: dict[str, np.ndarray] = field(repr=False)
    """The prediction at the compared samples."""


def cycle_count(run: MeasuredRun) -> int:
    """Whole cycles of the run that have a margin on both sides."""
    period = _period(run)
    span = float(run.time_s[-1] - run.time_s[0]) - 2.0 * MARGIN_S
    return max(0, int(math.floor(span / period + 1e-9)))


def cycle_slice(run: MeasuredRun, index: int) -> MeasuredRun:
    """The run's samples of cycle index with a margin either side (run_id gains '#index')."""
    period = _period(run)
    start = float(run.time_s[0]) + MARGIN_S + index * period
    lo, hi = np.searchsorted(run.time_s, [start - MARGIN_S - 0.5 / run.sample_rate_hz,
                                          start + period + MARGIN_S + 0.5 / run.sample_rate_hz])
    return replace(run, run_id=f"{run.run_id}#{index}", time_s=run.time_s[lo:hi],
                   channels={c: v[lo:hi] for c, v in run.channels.items()})


def compare_cycle(params: ParameterSet, piece: MeasuredRun, index: int, start_s: float,
                  harmonics: tuple[int, ...] = HARMONICS) -> Cycle | None:
    """One cycle's slice (cycle_slice) predicted and reduced to features; None when too
    little of it was recorded to judge."""
    period = _period(piece)
    expected = period * COMPARE_RATE_HZ
    if piece.time_s.size < 64:
        return None
    prepared = prepare(piece, rate_hz=COMPARE_RATE_HZ, edge_s=MARGIN_S)
    if prepared.index.size < MIN_COVERAGE * expected:
        return None
    grid = predict(params, prepared)
    predicted = {c: grid[c][prepared.index] for c in prepared.channels}
    residual = {c: prepared.measured[c] - predicted[c] for c in prepared.channels}
    return Cycle(index, start_s, features(phase_rad(prepared, start_s), residual, prepared.channels, harmonics),
                 prepared, predicted)


def phase_rad(prepared: PreparedRun, start_s: float) -> np.ndarray:
    """The excitation phase of each compared sample, 0 at the cycle's start."""
    assert prepared.frequency_hz is not None
    return 2.0 * math.pi * prepared.frequency_hz * (prepared.start_s + prepared.time_s - start_s)


def cycles(params: ParameterSet, run: MeasuredRun, harmonics: tuple[int, ...] = HARMONICS) -> Iterator[Cycle | None]:
    """Every whole cycle of a recorded run, compared in turn (None: a cycle too gappy to judge)."""
    first = float(run.time_s[0]) + MARGIN_S
    for k in range(cycle_count(run)):
        yield compare_cycle(params, cycle_slice(run, k), k, first + k * _period(run), harmonics)


def _period(run: MeasuredRun) -> float:
    if run.period_s is None:
        raise ValueError(f"run {run.run_id} has no excitation frequency: the watch compares whole excitation cycles")
    return run.period_s
