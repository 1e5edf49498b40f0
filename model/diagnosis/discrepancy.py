"""How far a model is from the rig on held-out runs, and where the error concentrates.

The diagnosis's summary leads with this: before naming causes, say how wrong the model
is. Per channel, the held-out NRMSE (RMS over the held-out runs) in multiples of the
channel's noise NRMSE (model/comparison/noise.py: the error a perfect model would have) and
the RMS error in the channel's unit. Then where it concentrates:

- channel: the one furthest above its noise;
- condition: the held-out run where that channel's error is largest, with its conditions;
- phase of the cycle: the phase bin (of ``PHASE_BINS``) where that channel's residual,
  averaged over whole cycles (model/diagnosis/metrics.py) and RMS over the periodic
  held-out runs, is largest; with the stroke (compression while the displacement rises).

The whole model's multiple is the RMS over channels of the NRMSE over that of the noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from model.comparison.grid import PreparedRun, nrmse
from model.diagnosis.metrics import PHASE_BINS, cycle_residual
from model.vocabulary import shown

Predictions = Mapping[str, Mapping[str, np.ndarray]]


def model_error(runs: Sequence[PreparedRun], predictions: Predictions) -> dict:
    """The held-out error of one model's predictions: per channel, and where it concentrates."""
    per_run = {run.run_id: nrmse(run, predictions[run.run_id]) for run in runs}
    channels: dict[str, dict[str, Any]] = {}
    for c in dict.fromkeys(c for run in runs for c in run.channels):
        held = [run for run in runs if c in run.channels]
        value = math.sqrt(np.mean([per_run[r.run_id][c] ** 2 for r in held]))
        noise = math.sqrt(np.mean([(r.noise_std[c] / r.scale[c]) ** 2 for r in held]))
        rms = math.sqrt(np.mean([(per_run[r.run_id][c] * r.scale[c]) ** 2 for r in held]))
        channels[c] = {"nrmse": value, "noise_nrmse": noise, "noise_multiple": value / noise if noise > 0 else math.inf,
                       "rms_error_si": rms, "rms_error": shown(c, rms)}
    total = math.sqrt(np.mean([v["nrmse"] ** 2 for v in channels.values()]))
    floor = math.sqrt(np.mean([v["noise_nrmse"] ** 2 for v in channels.values()]))
    worst = max(channels, key=lambda c: channels[c]["noise_multiple"])
    return {"noise_multiple": total / floor if floor > 0 else math.inf, "nrmse": total, "noise_nrmse": floor,
            "channels": channels, "worst_channel": worst, "worst_condition": _worst_run(runs, per_run, worst),
            "worst_phase": _worst_phase(runs, predictions, worst)}


def _worst_run(runs: Sequence[PreparedRun], per_run: Mapping[str, Mapping[str, float]], channel: str) -> dict:
    held = [run for run in runs if channel in run.channels]
    run = max(held, key=lambda r: per_run[r.run_id][channel])
    return {"run_id": run.run_id, "nrmse": per_run[run.run_id][channel],
            "conditions": {k: v for k, v in run.conditions().items()}}


def _worst_phase(runs: Sequence[PreparedRun], predictions: Predictions, channel: str) -> dict | None:
    folded, strokes = [], []
    for run in runs:
        cycle = cycle_residual(run, predictions[run.run_id]) if channel in run.channels else None
        if cycle is None:
            continue
        folded.append(cycle[channel])
        strokes.append(_velocity_by_phase(run))
    if not folded:
        return None
    rms = np.sqrt(np.nanmean(np.square(folded), axis=0))
    k = int(np.nanargmax(rms))
    velocity = float(np.nanmean([s[k] for s in strokes]))
    return {"phase_fraction": (k + 0.5) / PHASE_BINS, "residual_rms_si": float(rms[k]),
            "residual_rms": shown(channel, float(rms[k])),
            "stroke": "compression" if velocity > 0 else "extension"}


def _velocity_by_phase(run: PreparedRun) -> np.ndarray:
    """Mean velocity of the driving displacement per phase bin (+ = compression)."""
    period = run.period_s
    assert period
    t = run.time_s
    phase_bin = np.minimum(((t % period) / period * PHASE_BINS).astype(int), PHASE_BINS - 1)
    v = run.drive[1][run.index]
    counts = np.bincount(phase_bin, minlength=PHASE_BINS)
    return np.where(counts > 0, np.bincount(phase_bin, weights=v, minlength=PHASE_BINS) / np.maximum(counts, 1), np.nan)


def describe(error: Mapping, label: str) -> str:
    """One sentence: how far this model is from the rig, and where."""
    c = error["worst_channel"]
    ch = error["channels"][c]
    cond = ", ".join(f"{k} = {_level(v)}" for k, v in error["worst_condition"]["conditions"].items() if v is not None
                     or k == "load_ohm")
    phase = error["worst_phase"]
    where = f" at {cond}" if cond else ""
    if phase:
        where += f", around {phase['phase_fraction']:.2f} of the cycle ({phase['stroke']} stroke)"
    return (f"{label} is {error['noise_multiple']:.1f}x the measurement noise off on the held-out runs; worst "
            f"{c}: {ch['rms_error']} RMS ({ch['nrmse']:.2%} of range, {ch['noise_multiple']:.1f}x its noise), "
            f"largest{where}.")


def _level(value: object) -> str:
    return "open circuit" if value is None else f"{value:g}"
