"""Compile the model's numerical kernels once, into numba's on-disk cache
(model/compiled.py), so that no run or test pays for it: `python -m model.precompile`,
which `make` runs at install beside a short `regen simulate` (together about a minute and a
half on 2 cores; a changed model/ source means a fresh cache, which the next process
fills again).

numba compiles per signature, so each path is taken once: a whole run with its summary
and energy audit, the simulated rig's block-by-block stepping, the diagnosis's fits
(integrate with the forward sensitivities, evaluate with the constants' slopes) and its
balances.
"""

from __future__ import annotations

import numpy as np

from model import sensitivity
from model.comparison.measured_run import MeasuredRun
from model.diagnosis.balances import balance_data
from model.excitation import Sine
from model.experiment import Experiment
from model.parameters import ParameterSet, load_parameters
from model.simulator import Simulator
from model.solver import simulate
from model.system import N_STATES

RECORDED = ("displacement_m", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa", "speed_rad_s",
            "voltage_v", "current_a")


def main() -> None:
    params = load_parameters()
    sol = simulate(params, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.16, 0.2), 2000.0)
    sol.summary()
    run = MeasuredRun("precompile", "sine", sol.time_s, {c: sol.channels[c] for c in RECORDED}, 2000.0, 20.0, 0.16,
                      1.0, 0.025)
    balance_data(run, params)
    _stepping_and_sensitivities(params)


def _stepping_and_sensitivities(params: ParameterSet) -> None:
    sim = Simulator(params, 0.16, 1000.0)
    sim.warm_up()
    sim.set_load_ohm(20.0)
    moves = sensitivity.perturbed(params, ["k_t"], [1.0], sim.accumulator_l, sim.load_ohm)
    drive = np.zeros(8)
    states, slopes = sim.run_with_sensitivities(drive, drive, drive, sensitivity.constant_slopes(moves),
                                                np.zeros((N_STATES, 1)))
    sensitivity.channel_sensitivities(states, slopes, drive, drive, sim.constants, moves, ("force_n",))


if __name__ == "__main__":
    main()
