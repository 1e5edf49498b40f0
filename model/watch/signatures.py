"""What each candidate cause does to a cycle's features: its signature, the features'
change per unit step of it, by a finite difference of the cycle's own prediction.

A rig whose parameter p moved by dp, watched by a model that kept p, has residual features
changed by F(p + dp) - F(p) of the prediction from the same measured start (the start is
the rig's, whatever moved it), so a signature is the difference of two predictions of
the same cycle. The causes (``DIRECTIONS``) are the library's model mechanisms
(model/mechanisms.py, each by its first parameter; the motor's leakage also by its
laminar part, K_lk of Eq 19, through eta_v), the viscous friction C_v of Eq 26 (an oil
whose viscosity changes), and a gain error of each measured channel (a sensor drifting:
the residual moves by the gain step times the signal, so its signature is the predicted
channel's own features). The sensor skew is left out: a constant delay is a steady bias
the good cycles take in, and the watch looks for change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from model.comparison.prediction import predict
from model.mechanisms import MECHANISMS
from model.parameters import ParameterSet
from model.vocabulary import COMPARED_CHANNELS
from model.watch.cycles import Cycle, phase_rad
from model.watch.features import HARMONICS, features, per_channel

GAIN = "gain:"
"""Prefix of a sensor-gain direction's parameter: gain:<channel>, a relative gain change."""
STEP_FRACTION = 0.1
"""A mechanism's difference step, as a share of its parameter's scale (model/mechanisms.py)."""


@dataclass(frozen=True)
class Direction:
    """One candidate cause: the mechanism it names and the parameter it moves, by step (SI)."""

    mechanism: str
    parameter: str
    step: float

    @property
    def name(self) -> str:
        return f"{self.mechanism}({self.parameter})"

    @property
    def is_gain(self) -> bool:
        return self.parameter.startswith(GAIN)


def _directions() -> tuple[Direction, ...]:
    library = tuple(Direction(m.id, m.parameters[0].name, STEP_FRACTION * m.parameters[0].scale)
                    for m in MECHANISMS if not m.is_measurement)
    own = (Direction("viscous_friction", "c_v_nm_s_rad", 1.0e-3), Direction("motor_leakage", "eta_v_nominal", -0.01))
    gains = tuple(Direction("sensor_gain", f"{GAIN}{c}", 0.01) for c in COMPARED_CHANNELS)
    return library + own + gains


DIRECTIONS = _directions()


def signatures(params: ParameterSet, cycles: Sequence[Cycle], directions: Sequence[Direction] = DIRECTIONS,
               harmonics: tuple[int, ...] = HARMONICS) -> np.ndarray:
    """(len(directions), features) signatures per unit step (one step = Direction.step),
    the mean over the cycles given; a gain direction on a channel a run does not record
    is all zeros."""
    return np.mean([_cycle_signatures(params, c, directions, harmonics) for c in cycles], axis=0)


def _cycle_signatures(params: ParameterSet, cycle: Cycle, directions: Sequence[Direction],
                      harmonics: tuple[int, ...]) -> np.ndarray:

    run, channels = cycle.prepared, cycle.prepared.channels
    phase = phase_rad(run, cycle.start_s)
    base = features(phase, cycle.predicted, channels, harmonics)
    rows = []
    for d in directions:
        if d.is_gain:
            rows.append(_gain_signature(d, channels, features(phase, cycle.predicted, channels, harmonics), harmonics))
            continue
        moved = params.with_values({d.parameter: float(params[d.parameter]) + d.step}, origin="watch signature")
        grid = predict(moved, run)
        rows.append(features(phase, {c: grid[c][run.index] for c in channels}, channels, harmonics) - base)
    return np.array(rows)


def _gain_signature(direction: Direction, channels: Sequence[str], predicted: np.ndarray,
                    harmonics: tuple[int, ...]) -> np.ndarray:
    channel = direction.parameter.removeprefix(GAIN)
    row = np.zeros_like(predicted)
    if channel in channels:
        n, k = per_channel(harmonics), list(channels).index(channel)
        row[k * n:(k + 1) * n] = direction.step * predicted[k * n:(k + 1) * n]
    return row
