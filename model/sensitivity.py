"""Exact parameter sensitivities of a run: d(channels)/d(parameters) in one integration.

The fits of the diagnosis (model/diagnosis/fitting.py) need the Jacobian of every compared
channel in every fitted parameter. By finite differences that is one simulation per
parameter, each inside the integrator's error (rtol) at its step size; here it is the
forward sensitivities S = dy/dp integrated along the states' own steps
(model/rosenbrock.py: the same ROS2 steps; one integration with 12-18 parameters costs
about four simulations, where differences cost one per parameter), with the rates' slopes in the model's
constants written beside each law (model/system.py's evaluate, fc):

    dS/dt = J S + (df/dc) (dc/dp),     S(0) = dy0/dp

then the channels' slopes d(channel)/dp = (d channel/dy) S + d channel/dc (dc/dp).

Two parts are taken by differences where they are exact to round-off, not derived by hand:

- dc/dp, the constants' slopes in the parameters (``constant_slopes``): build_constants is
  linear in almost every parameter, and a central difference of a smooth map is exact to
  ~1e-10 where the integrator's error does not enter;
- the channels' slopes, by a difference of the channel table (model/derived.py) along
  (S, dc/dp): the table is algebraic in the states, the difference has no integrator in it.

A parameter that moves a constant outside system.SENSITIVE has no analytic slope
(``NotDifferentiable``); a caller takes it by differences of whole simulations.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from model.derived import DERIVED_NAMES
from model.derived_kernel import N_CHANNELS, derive_block
from model.parameters import ParameterError, ParameterSet
from model.system import SENSITIVE, Constants, build_constants, constant

RELATIVE_STEP = 1e-6
"""The differences' step, relative to the parameter's scale (its value, or the typical
magnitude the caller gives): the maps are smooth, so the central differences of
build_constants err by ~step^2 and the one-sided ones of the channel table by ~step, with
round-off near 1e-16 / step."""


class NotDifferentiable(ValueError):
    """A parameter moves a constant whose rates' slope evaluate() does not write."""


@dataclass(frozen=True)
class Perturbed:
    """One parameter moved by its difference step: the run's constants on either side."""

    name: str
    up: float
    """The offset of the set ``high`` was built from (0: the parameter's upper bound)."""
    down: float
    """The offset of the set ``low`` was built from (<= 0)."""
    high: Constants
    low: Constants

    @property
    def side(self) -> tuple[float, Constants]:
        """The one-sided difference's offset and constants: up, unless a bound left it none."""
        return (self.up, self.high) if self.up != 0.0 else (self.down, self.low)


def perturbed(params: ParameterSet, names: Sequence[str], scales: Sequence[float], accumulator_l: float,
              load_ohm: float | None) -> list[Perturbed]:
    """Each parameter moved up and down by RELATIVE_STEP of the larger of its value and
    scale (one-sided inside a schema bound), with the run's constants built on either side."""
    out = []
    for name, scale in zip(names, scales):
        step = RELATIVE_STEP * max(abs(params[name]), scale)
        plus, minus = either_side(params, name, step)
        out.append(Perturbed(name, plus[name] - params[name], minus[name] - params[name],
                             build_constants(plus, accumulator_l, load_ohm), build_constants(minus, accumulator_l, load_ohm)))
    return out


def moved(params: ParameterSet, name: str, step: float) -> ParameterSet:
    """params with name moved by step (origin "sensitivity")."""
    return params.with_values({name: params[name] + step}, origin="sensitivity")


def either_side(params: ParameterSet, name: str, step: float) -> tuple[ParameterSet, ParameterSet]:
    """(params moved up, moved down): by step each way where the schema's range allows,
    one-sided at a bound (the unmoved set on that side)."""
    try:
        plus = moved(params, name, step)
    except ParameterError:
        return params, moved(params, name, -step)
    try:
        return plus, moved(params, name, -step)
    except ParameterError:
        return plus, params


def constant_slopes(moves: Sequence[Perturbed]) -> np.ndarray:
    """dc/dp, (N_SENSITIVE, P): the slopes of system.SENSITIVE's constants in each
    parameter, by central differences of build_constants. Raises NotDifferentiable
    naming a parameter that moves any other constant."""
    out = np.empty((len(SENSITIVE), len(moves)))
    for k, m in enumerate(moves):
        others = [f for f in Constants._fields
                  if f not in SENSITIVE and f != "added" and getattr(m.high, f) != getattr(m.low, f)]
        if others:
            raise NotDifferentiable(f"{m.name} moves the constants {', '.join(others)}, which have no analytic slope")
        out[:, k] = [(constant(m.high, c) - constant(m.low, c)) / (m.up - m.down) for c in SENSITIVE]
    return out


def has_slopes(params: ParameterSet, name: str, scale: float, accumulator_l: float, load_ohm: float | None) -> bool:
    """Whether a parameter moves only constants with analytic slopes in a run's conditions
    (else a caller takes it by differences of whole simulations)."""
    try:
        constant_slopes(perturbed(params, [name], [scale], accumulator_l, load_ohm))
    except NotDifferentiable:
        return False
    return True


def start_slopes(params: ParameterSet, moves: Sequence[Perturbed], y0: np.ndarray,
                 start: Callable[[ParameterSet], np.ndarray]) -> np.ndarray:
    """d(start state)/d(parameter), (N_STATES, P): a one-sided difference of start (the
    state a run starts in, for a parameter set) along each move's step."""
    s0 = np.zeros((y0.size, len(moves)))
    for k, m in enumerate(moves):
        offset, _ = m.side
        s0[:, k] = (start(moved(params, m.name, offset)) - y0) / offset
    return s0


def channel_sensitivities(states: np.ndarray, state_slopes: np.ndarray, xs: np.ndarray, vs: np.ndarray,
                          c: Constants, moves: Sequence[Perturbed],
                          channels: Sequence[str]) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
    """The named channels at every sample and their slopes in the parameters, {parameter:
    {channel: slope}}, from the states (N_STATES, n), their slopes (P, N_STATES, n), the
    inputs and the run's constants c: a difference of the channel table along each
    parameter's (S, dc/dp), to the side its step was taken (the table is algebraic: the
    difference's error is the step's, ~1e-6 relative, with no integrator in it)."""
    base = derived_channels(states, xs, vs, c, channels)
    slopes: dict[str, dict[str, np.ndarray]] = {}
    with np.errstate(all="ignore"):  # a diverged simulation's samples: the fit gives them no slope
        for k, m in enumerate(moves):
            offset, constants = m.side
            moved_channels = derived_channels(states + offset * state_slopes[k], xs, vs, constants, channels)
            slopes[m.name] = {name: (moved_channels[name] - base[name]) / offset for name in channels}
    return base, slopes


def derived_channels(states: np.ndarray, xs: np.ndarray, vs: np.ndarray, c: Constants,
                     channels: Sequence[str]) -> dict[str, np.ndarray]:
    """The named channels of the table (and the drive's own) from the states (N_STATES, n)."""
    derived = np.empty((N_CHANNELS, states.shape[1]))
    derive_block(np.array(states), xs, vs, c, derived)  # uses its states up: a copy
    drive = {"displacement_m": xs, "velocity_m_s": vs}
    return {name: derived[DERIVED_NAMES.index(name)] if name in DERIVED_NAMES else drive[name] for name in channels}
