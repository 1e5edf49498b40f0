"""regen's physics: the regenerative hydraulic shock absorber of Wang et al. (2016) and
what learns from data. Imports neither daq/ nor campaign/.

The names below are loaded on first use, so that importing one light module of model/
(model.vocabulary, which daq/ reads) does not load the simulator and numba with it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from model.excitation import Hold, MeasuredDisplacement, RoadProfile, Sine
    from model.experiment import Experiment
    from model.parameters import ParameterError, ParameterSet, load_parameters
    from model.simulator import Block, Simulator
    from model.solution import Solution
    from model.solver import simulate

HOMES = {
    "Hold": "model.excitation", "MeasuredDisplacement": "model.excitation", "RoadProfile": "model.excitation",
    "Sine": "model.excitation", "Experiment": "model.experiment", "ParameterError": "model.parameters",
    "ParameterSet": "model.parameters", "load_parameters": "model.parameters", "Block": "model.simulator",
    "Simulator": "model.simulator", "Solution": "model.solution", "simulate": "model.solver",
}
"""Each exported name -> the module that defines it."""

__all__ = [
    "Block", "Experiment", "Hold", "MeasuredDisplacement", "ParameterError", "ParameterSet",
    "RoadProfile", "Simulator", "Sine", "Solution", "load_parameters", "simulate",
]


def __getattr__(name: str) -> Any:
    if name not in HOMES:
        raise AttributeError(f"module 'model' has no attribute {name!r}")
    return getattr(importlib.import_module(HOMES[name]), name)
