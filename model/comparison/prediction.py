"""The model's prediction for a measured run, driven by the run's own displacement on its
comparison grid (grid.py), started where ``start`` says (window.py):

``Start.MEASURED`` (the diagnosis). A run need not start with the rig at rest (a
recording can begin while the shaft turns), so the model starts from the measured initial
pressures, speed and current rather than from rest (model/system.py's initial_state): ln P
for the four pressure states, with the accumulator's liquid side at the line pressure
measured at its port.

``Start.SETTLED`` (the validation report, which judges the model's settled response). The
model starts from rest. A run that starts at rest (speed below
model.identification.records.MIN_SPEED_RAD_S) is predicted as it is. A run that starts in
motion (the rig settled before recording) is preceded by LEAD_IN_CYCLES copies of its
drive's last whole cycle counted from its start, so the phase runs on without a jump: the
0.75 L accumulator at 1 Hz/25 mm settles to 0.1 % of its mean speed within 15 cycles.
Some settled responses repeat every two cycles, not every one (open circuit at 1 Hz/20 mm:
cycle mean speeds alternate 96 and 103 rad/s); which of the two phases a run is in depends
on its history before the record, which the record does not hold. Both phases are
simulated (LEAD_IN_CYCLES and one cycle more) and the one nearer the measured speed over
the comparison window is kept; for a response that repeats every cycle the two are the
same.
"""

from __future__ import annotations

import math

import numpy as np

from model.comparison.grid import PreparedRun
from model.comparison.window import Start, comparison_window
from model.identification.records import MIN_SPEED_RAD_S
from model.parameters import ParameterSet
from model.simulator import Simulator
from model.system import Y_ACC, Y_CAP, Y_CURRENT, Y_LINE, Y_OMEGA, Y_ROD

RTOL = 1e-5
"""Integrator tolerance for predictions: ten times tighter than simulate()'s default, so
that the adaptive step pattern, which changes discretely with the parameters, does not
make the fitted cost rough at the scale of a finite-difference step."""
MIN_ABSOLUTE_PA = 1.0e3
"""Floor on a measured absolute pressure used as a log-pressure state."""
LEAD_IN_CYCLES = 20

PRESSURE_STATES = ((Y_CAP, "p_cap_pa"), (Y_ROD, "p_rod_pa"), (Y_LINE, "p_acc_pa"), (Y_ACC, "p_acc_pa"))


def predict(params: ParameterSet, run: PreparedRun, start: Start = Start.MEASURED) -> dict[str, np.ndarray]:
    """Every model channel on the run's comparison grid (k / rate_hz from grid sample 0)."""
    if start is Start.MEASURED:
        return _simulate(params, run, run.drive, from_measured=True)
    return _settled(params, run)


def lead_in_cycles(initial_speed_rad_s: float) -> tuple[int, ...]:
    """No lead-in for a run that starts at rest; otherwise both phases of a two-cycle response."""
    return (0,) if abs(initial_speed_rad_s) < MIN_SPEED_RAD_S else (LEAD_IN_CYCLES, LEAD_IN_CYCLES + 1)


def lead_in(series: np.ndarray, cycle_samples: int, cycles: int) -> np.ndarray:
    """cycles copies of the last whole cycle counted from the first sample."""
    whole = (series.size - 1) // cycle_samples
    if whole < 1:
        raise ValueError(f"shorter than one excitation cycle ({cycle_samples} samples)")
    first = (whole - 1) * cycle_samples
    return np.tile(series[first:first + cycle_samples], cycles)


def _settled(params: ParameterSet, run: PreparedRun) -> dict[str, np.ndarray]:
    """Of the lead-ins lead_in_cycles allows, the prediction nearest the measured speed over the window."""
    window = comparison_window(run, Start.SETTLED)
    assert run.period_s is not None  # comparison_window has a settled window only for a periodic run
    speed, at = run.measured["speed_rad_s"][window], run.index[window]
    cycle = round(run.period_s * run.rate_hz)
    candidates = (_led_in(params, run, cycle, cycles) for cycles in lead_in_cycles(run.initial.get("speed_rad_s", 0.0)))
    return min(candidates, key=lambda p: float(np.mean((p["speed_rad_s"][at] - speed) ** 2)))


def _led_in(params: ParameterSet, run: PreparedRun, cycle_samples: int, cycles: int) -> dict[str, np.ndarray]:
    """The prediction from rest after cycles lead-in cycles, on the run's grid (the lead-in cut off)."""
    if cycles == 0:
        return _simulate(params, run, run.drive, from_measured=False)
    lead = [lead_in(series, cycle_samples, cycles) for series in run.drive]
    drive = tuple(np.concatenate([a, b]) for a, b in zip(lead, run.drive))
    channels = _simulate(params, run, drive, from_measured=False)
    return {name: values[lead[0].size:] for name, values in channels.items()}


def _simulate(params: ParameterSet, run: PreparedRun, drive: tuple[np.ndarray, ...],
              from_measured: bool) -> dict[str, np.ndarray]:
    x, v, a = drive
    sim = Simulator(params, run.accumulator_l, run.rate_hz, initial_displacement_m=float(x[0]),
                    initial_velocity_m_s=float(v[0]), initial_acceleration_m_s2=float(a[0]), rtol=RTOL)
    sim.set_load_ohm(run.load_ohm)
    if from_measured:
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
