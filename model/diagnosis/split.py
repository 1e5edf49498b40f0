"""Which runs calibrate and fit, and which are held out to measure the gain.

The split holds out whole conditions, so the gain is measured on conditions the fits
never saw. Rule (``split_runs`` without an explicit hold-out): of the conditions that
vary across the runs (load, accumulator, frequency, amplitude, in that order of
preference on a tie), take the one with the most levels; hold out its levels nearest
the median level first (interpolation is what a model is asked for; the higher level on a
tie), as many as bring the held-out share of runs closest to 1 - train_fraction, keeping
at least one level for training. An open circuit is a load level of its own. When no
condition varies, whole runs are held out instead (every k-th run), and the split says so.

An explicit hold-out, ``{"load_ohm": [30.0]}``, holds out the runs at those levels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from model.comparison.measured_run import MeasuredRun

CONDITIONS = ("load_ohm", "accumulator_l", "frequency_hz", "amplitude_m")
DEFAULT_TRAIN_FRACTION = 0.7


class SplitError(ValueError):
    """A hold-out that leaves no training or no held-out runs, or names an unknown condition."""


@dataclass(frozen=True)
class Split:
    condition: str | None
    held_out_levels: tuple[float | None, ...]
    train: tuple[str, ...]
    held_out: tuple[str, ...]
    rule: str

    def to_json(self) -> dict[str, object]:
        return {"condition": self.condition, "held_out_levels": list(self.held_out_levels),
                "train": list(self.train), "held_out": list(self.held_out), "rule": self.rule}


def split_runs(runs: Sequence[MeasuredRun], train_fraction: float = DEFAULT_TRAIN_FRACTION,
               hold_out: Mapping[str, Sequence[float | None]] | None = None) -> Split:
    """Split runs into training and held-out runs by whole conditions."""
    if len(runs) < 2:
        raise SplitError(f"the diagnosis needs at least 2 runs (one to fit, one to hold out); got {len(runs)}")
    if not 0.0 < train_fraction < 1.0:
        raise SplitError(f"train_fraction must lie in (0, 1), got {train_fraction}")
    if hold_out:
        return _explicit(runs, hold_out)
    varying = [c for c in CONDITIONS if len(_levels(runs, c)) >= 2]
    if not varying:
        return _by_run(runs, train_fraction)
    condition = max(varying, key=lambda c: (len(_levels(runs, c)), -CONDITIONS.index(c)))
    levels = _preferred_order(_levels(runs, condition))
    target = (1.0 - train_fraction) * len(runs)
    best = min(range(1, len(levels)), key=lambda k: abs(_count(runs, condition, levels[:k]) - target))
    chosen = tuple(levels[:best])
    rule = (f"held out every run at {condition} = {_text(chosen)} (the levels nearest the median of "
            f"{len(levels)}, held-out share nearest {1 - train_fraction:.0%})")
    return _make(runs, condition, chosen, rule)


def _explicit(runs: Sequence[MeasuredRun], hold_out: Mapping[str, Sequence[float | None]]) -> Split:
    if len(hold_out) != 1:
        raise SplitError(f"hold out one condition at a time; got {', '.join(hold_out)}")
    (condition, wanted), = hold_out.items()
    if condition not in CONDITIONS:
        raise SplitError(f"--hold-out {condition}: unknown condition; use one of {', '.join(CONDITIONS)}")
    present = _levels(runs, condition)
    chosen = tuple(lv for lv in present if any(_same(lv, w) for w in wanted))
    missing = [w for w in wanted if not any(_same(lv, w) for lv in present)]
    if missing:
        raise SplitError(f"--hold-out {condition}={_text(tuple(missing))}: no run has that level; "
                         f"the runs have {_text(present)}")
    return _make(runs, condition, chosen, f"held out every run at {condition} = {_text(chosen)} (as asked)")


def _by_run(runs: Sequence[MeasuredRun], train_fraction: float) -> Split:
    every = max(2, round(1.0 / (1.0 - train_fraction)))
    held = tuple(r.run_id for i, r in enumerate(runs) if i % every == every - 1)
    train = tuple(r.run_id for r in runs if r.run_id not in held)
    rule = (f"no condition varies across the runs: held out every {every}th run (repeats of one "
            "condition, so the gain is measured on runs, not on new conditions)")
    return Split(None, (), train, held, rule)


def _make(runs: Sequence[MeasuredRun], condition: str, chosen: tuple, rule: str) -> Split:
    held = tuple(r.run_id for r in runs if any(_same(_value(r, condition), lv) for lv in chosen))
    train = tuple(r.run_id for r in runs if r.run_id not in held)
    if not train or not held:
        raise SplitError(f"holding out {condition} = {_text(chosen)} leaves {len(train)} training and "
                         f"{len(held)} held-out runs; hold out a level that some but not all runs have")
    return Split(condition, chosen, train, held, rule)


def _value(run: MeasuredRun, condition: str) -> float | None:
    return run.conditions()[condition]


def _levels(runs: Sequence[MeasuredRun], condition: str) -> tuple[float | None, ...]:
    levels: list[float | None] = []
    for run in runs:
        v = _value(run, condition)
        if condition != "load_ohm" and v is None:
            continue
        if not any(_same(v, lv) for lv in levels):
            levels.append(v)
    return tuple(sorted(levels, key=lambda v: math.inf if v is None else v))


def _preferred_order(levels: tuple[float | None, ...]) -> list[float | None]:
    """Levels nearest the median first; the higher on a tie."""
    mid = (len(levels) - 1) / 2.0
    return sorted(levels, key=lambda lv: (abs(levels.index(lv) - mid), -levels.index(lv)))


def _count(runs: Sequence[MeasuredRun], condition: str, levels: Sequence[float | None]) -> int:
    return sum(any(_same(_value(r, condition), lv) for lv in levels) for r in runs)


def _same(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-12)


def _text(levels: tuple) -> str:
    return ", ".join("open circuit" if lv is None else f"{lv:g}" for lv in levels)
