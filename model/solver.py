"""The one solver interface: simulate(params, experiment) -> Solution.

A whole run is the Simulator (model/simulator.py) advanced over the experiment's
excitation in one block, so the simulated rig and offline simulation share every line of
numerics.
"""

from __future__ import annotations

import numpy as np

from model.experiment import Experiment
from model.parameters import ParameterSet
from model.simulator import DEFAULT_RTOL, Simulator
from model.solution import Solution, summary_window
from model.window_sums import WindowSums

DEFAULT_SAMPLE_RATE_HZ = 10_000.0


def simulate(params: ParameterSet, experiment: Experiment, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
             rtol: float = DEFAULT_RTOL) -> Solution:
    """Integrate one experiment from rest; output sampled at sample_rate_hz (10 kHz)."""
    n = int(round(experiment.duration_s * sample_rate_hz)) + 1
    t = np.arange(n, dtype=float)
    t /= sample_rate_hz  # np.arange(n) / sample_rate_hz, without its integer array (a third of the time)
    x, v, a = experiment.excitation.sample(t)
    sim = simulator_for(params, experiment, sample_rate_hz, rtol, (float(x[0]), float(v[0]), float(a[0])))
    sums = WindowSums(t, summary_window(t, experiment.period_s).start)  # the summary's, taken with the channels
    block = sim.run_from_present(x, v, a, sums)
    return Solution(time_s=t, channels=block.channels, conditions=conditions_of(experiment), constants=sim.constants,
                    j_t=params["j_t_kg_m2"], l_in=params["l_in_h"], period_s=experiment.period_s,
                    stats=stats_of(sim), window_sums=sums)


def simulator_for(params: ParameterSet, experiment: Experiment, sample_rate_hz: float, rtol: float,
                  initial_input: tuple[float, float, float]) -> Simulator:
    """The Simulator of an experiment, at rest, its load and drive set; initial_input the
    excitation's displacement, velocity and acceleration at time 0."""
    x0, v0, a0 = initial_input
    sim = Simulator(params, experiment.accumulator_l, sample_rate_hz, initial_displacement_m=x0,
                    initial_velocity_m_s=v0, initial_acceleration_m_s2=a0, rtol=rtol)
    sim.set_load_ohm(experiment.load_ohm)
    sim.set_drive_speed_rad_s(experiment.drive_speed_rad_s)
    return sim


def stats_of(sim: Simulator) -> dict[str, int]:
    """The integrator's counts so far, by name (Solution.stats)."""
    return dict(zip(("rhs_evaluations", "jacobian_evaluations", "steps", "rejected_steps"), (int(s) for s in sim.stats)))


def conditions_of(experiment: Experiment) -> dict:
    """The run's conditions as Solution.conditions gives them."""
    return {
        "kind": experiment.kind,
        "load_ohm": experiment.load_ohm,
        "accumulator_l": experiment.accumulator_l,
        "duration_s": experiment.duration_s,
        "drive_speed_rad_s": experiment.drive_speed_rad_s,
        **_excitation_conditions(experiment),
    }


def _excitation_conditions(experiment: Experiment) -> dict:
    exc = experiment.excitation
    out = {"excitation": type(exc).__name__}
    for name in ("frequency_hz", "amplitude_m", "road_class", "speed_m_s", "seed"):
        if hasattr(exc, name):
            out[name] = getattr(exc, name)
    return out
