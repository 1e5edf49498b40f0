"""The model's prediction for a measured run: driven by the run's own displacement and
started from the state the run starts in.

A run need not start with the rig at rest (a recording can begin while the shaft turns),
so the model starts from the measured initial pressures, speed and current rather than
from rest (model/system.py's initial_state): ln P for the four pressure states, with the
accumulator's liquid side at the line pressure measured at its port.
"""

from __future__ import annotations

import math

import numpy as np

from model.comparison.grid import PreparedRun
from model.parameters import ParameterSet
from model.simulator import Simulator
from model.system import Y_ACC, Y_CAP, Y_CURRENT, Y_LINE, Y_OMEGA, Y_ROD

RTOL = 1e-5
"""Integrator tolerance for predictions: ten times tighter than simulate()'s default, so
that the adaptive step pattern, which changes discretely with the parameters, does not
make the fitted cost rough at the scale of a finite-difference step."""
MIN_ABSOLUTE_PA = 1.0e3
"""Floor on a measured absolute pressure used as a log-pressure state."""

PRESSURE_STATES = ((Y_CAP, "p_cap_pa"), (Y_ROD, "p_rod_pa"), (Y_LINE, "p_acc_pa"), (Y_ACC, "p_acc_pa"))


def predict(params: ParameterSet, run: PreparedRun) -> dict[str, np.ndarray]:
    """Every model channel on the run's comparison grid (k / rate_hz from its start)."""
    x, v, a = run.drive
    sim = Simulator(params, run.accumulator_l, run.rate_hz, initial_displacement_m=float(x[0]),
                    initial_velocity_m_s=float(v[0]), initial_acceleration_m_s2=float(a[0]), rtol=RTOL)
    sim.set_load_ohm(run.load_ohm)
    _start_from_measured(sim, run)
    return sim.run(x[1:], v[1:], a[1:], include_present=True).channels


def _start_from_measured(sim: Simulator, run: PreparedRun) -> None:
    p_atm = sim.constants.p_atm
    for state, channel in PRESSURE_STATES:
        if channel in run.initial:
            sim.y[state] = math.log(max(run.initial[channel] + p_atm, MIN_ABSOLUTE_PA))
    if "speed_rad_s" in run.initial:
        sim.y[Y_OMEGA] = run.initial["speed_rad_s"]
    if "current_a" in run.initial and run.load_ohm is not None:
        sim.y[Y_CURRENT] = run.initial["current_a"]
