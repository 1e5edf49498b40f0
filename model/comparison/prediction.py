"""The model's prediction for a measured run: driven by the run's own displacement and
started from the state the run starts in, or settled from rest (start.py).

A run need not start with the rig at rest (a recording can begin while the shaft turns),
so the model starts from the measured initial pressures, speed and current rather than
from rest (model/system.py's initial_state): ln P for the four pressure states, with the
accumulator's liquid side at the line pressure measured at its port.

A run prepared with Start.SETTLED (the validation report) starts from rest, after its
lead-in if it has one: of start.PHASES, the one nearer the measured speed over the window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from model import sensitivity
from model.comparison.grid import PreparedRun
from model.comparison.start import PHASES, Start
from model.comparison.window import comparison_window
from model.parameters import ParameterSet
from model.simulator import Simulator
from model.system import N_STATES, Y_ACC, Y_CAP, Y_CURRENT, Y_LINE, Y_OMEGA, Y_ROD

RTOL = 1e-5
"""Integrator tolerance for predictions: ten times tighter than simulate()'s default, so
that the adaptive step pattern, which changes discretely with the parameters, does not
make the fitted cost rough at the scale of a finite-difference step (and the validation
report's open-circuit runs are off the converged ones by 3 % NRMSE at 1e-4)."""
MIN_ABSOLUTE_PA = 1.0e3
"""Floor on a measured absolute pressure used as a log-pressure state."""

PRESSURE_STATES = ((Y_CAP, "p_cap_pa"), (Y_ROD, "p_rod_pa"), (Y_LINE, "p_acc_pa"), (Y_ACC, "p_acc_pa"))


def predict(params: ParameterSet, run: PreparedRun) -> dict[str, np.ndarray]:
    """Every model channel on the run's comparison grid (k / rate_hz from its start)."""
    if run.start is Start.SETTLED:
        return _settled(params, run)
    return _simulate(params, run, run.drive, from_measured=True)


def predict_with_sensitivities(params: ParameterSet, run: PreparedRun, names: Sequence[str],
                               scales: Sequence[float]) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
    """predict()'s compared channels on the run's grid from the measured start, and their
    slopes in the parameters names ({name: {channel: slope}}), from one integration with
    the forward sensitivities (model/sensitivity.py; scales: each parameter's typical
    magnitude, for its difference steps). Raises sensitivity.NotDifferentiable for a
    parameter without analytic slopes."""
    if run.start is not Start.MEASURED:
        raise ValueError(f"{run.run_id}: sensitivities are taken from the measured start only")
    moves = sensitivity.perturbed(params, names, scales, run.accumulator_l, run.load_ohm)
    dc_dp = sensitivity.constant_slopes(moves)
    x, v, a = run.drive
    sim = _simulator(params, run, run.drive, from_measured=True)
    states, slopes = sim.run_with_sensitivities(x, v, a, dc_dp, _start_slopes(params, run, moves, sim.y))
    return sensitivity.channel_sensitivities(states, slopes, x, v, sim.constants, moves, run.channels)


def _start_slopes(params: ParameterSet, run: PreparedRun, moves: Sequence[sensitivity.Perturbed],
                  y0: np.ndarray) -> np.ndarray:
    """d(start state)/d(parameter), (N_STATES, P): zero where every state is measured; where
    one is not, the rest state's slope (its return pressure), by a difference of the start."""
    measured = {channel for _, channel in PRESSURE_STATES} | {"speed_rad_s"}
    if measured <= set(run.initial) and ("current_a" in run.initial or run.load_ohm is None):
        return np.zeros((N_STATES, len(moves)))
    return sensitivity.start_slopes(params, moves, y0, lambda moved: _simulator(moved, run, run.drive, True).y)


def _settled(params: ParameterSet, run: PreparedRun) -> dict[str, np.ndarray]:
    """From rest; of the lead-ins, the prediction nearest the measured speed over the window."""
    if not run.lead_in:
        return _simulate(params, run, run.drive, from_measured=False)
    assert run.period_s is not None  # the preparation gives a lead-in only to a periodic run
    window = comparison_window(run)
    speed, at = run.measured["speed_rad_s"][window], run.index[window]
    candidates = (_led_in(params, run, round(cycles * run.period_s * run.rate_hz)) for cycles in PHASES)
    return min(candidates, key=lambda p: float(np.mean((p["speed_rad_s"][at] - speed) ** 2)))


def _led_in(params: ParameterSet, run: PreparedRun, samples: int) -> dict[str, np.ndarray]:
    """From rest after the lead-in's last samples, on the run's grid (the lead-in cut off)."""
    drive = tuple(np.concatenate([lead[lead.size - samples:], d]) for lead, d in zip(run.lead_in, run.drive))
    return {name: values[samples:] for name, values in _simulate(params, run, drive, from_measured=False).items()}


def _simulate(params: ParameterSet, run: PreparedRun, drive: tuple[np.ndarray, ...],
              from_measured: bool) -> dict[str, np.ndarray]:
    x, v, a = drive
    sim = _simulator(params, run, drive, from_measured)
    return sim.run_from_present(x.copy(), v.copy(), a.copy()).channels  # channels of their own, not the run's drive


def _simulator(params: ParameterSet, run: PreparedRun, drive: tuple[np.ndarray, ...],
               from_measured: bool) -> Simulator:
    """The model at the drive's first sample, loaded as the run, at rest or in the run's measured state."""
    x, v, a = drive
    sim = Simulator(params, run.accumulator_l, run.rate_hz, initial_displacement_m=float(x[0]),
                    initial_velocity_m_s=float(v[0]), initial_acceleration_m_s2=float(a[0]), rtol=RTOL)
    sim.set_load_ohm(run.load_ohm)
    if from_measured:
        _start_from_measured(sim, run)
    return sim


def _start_from_measured(sim: Simulator, run: PreparedRun) -> None:
    p_atm = sim.constants.p_atm
    for state, channel in PRESSURE_STATES:
        if channel in run.initial:
            sim.y[state] = math.log(max(run.initial[channel] + p_atm, MIN_ABSOLUTE_PA))
    if "speed_rad_s" in run.initial:
        sim.y[Y_OMEGA] = run.initial["speed_rad_s"]
    if "current_a" in run.initial and run.load_ohm is not None:
        sim.y[Y_CURRENT] = run.initial["current_a"]
