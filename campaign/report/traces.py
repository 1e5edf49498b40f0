"""What the report keeps of a run for its figures: a few cycles over time and one cycle
for the loops, thinned, so an archive's figures are drawn from a few kilobytes per run
after each run's samples are released."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from campaign.report.run_comparison import Comparison
from model.thinning import thinned

TIME_CYCLES = 3
"""Cycles shown over time (Figs 11-14, 16-17): the last ones of the window."""
TIME_POINTS = 1500
LOOP_POINTS = 1000
TIME_CHANNELS = ("p_motor_pa", "speed_rad_s", "voltage_v", "power_reg_w")
LOOP_CHANNELS = ("displacement_m", "velocity_m_s", "force_n")


@dataclass(frozen=True)
class RunTraces:
    """time: time_s from the start of the shown cycles, and per channel measured and
    predicted; loop: the same for the window's last whole cycle."""

    run_id: str
    kind: str
    conditions: dict
    time: dict[str, np.ndarray] = field(repr=False)
    loop: dict[str, np.ndarray] = field(repr=False)


def run_traces(c: Comparison) -> RunTraces:
    per = c.period_s * c.sample_rate_hz
    stop = c.window.stop
    shown = slice(max(c.window.start, stop - 1 - int(round(TIME_CYCLES * per))), stop)
    last = slice(max(c.window.start, stop - 1 - int(round(per))), stop)
    return RunTraces(c.run_id, c.kind, c.conditions, _series(c, shown, TIME_CHANNELS, TIME_POINTS),
                     _series(c, last, LOOP_CHANNELS, LOOP_POINTS))


def _series(c: Comparison, samples: slice, names: tuple[str, ...], points: int) -> dict[str, np.ndarray]:
    t = c.time_s[samples]
    out = {"time_s": t - t[0]}
    for name in names:
        if name in c.measured and name in c.predicted:
            out[f"{name}/measured"] = c.measured[name][samples]
            out[f"{name}/predicted"] = c.predicted[name][samples]
    return {name: values.copy() for name, values in thinned(out, points).items()}  # views would hold the run
