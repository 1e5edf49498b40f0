"""regen's physics: the regenerative hydraulic shock absorber of Wang et al. (2016) and
what learns from data. Imports neither daq/ nor campaign/."""

from model.excitation import Hold, MeasuredDisplacement, RoadProfile, Sine
from model.experiment import Experiment
from model.parameters import ParameterError, ParameterSet, load_parameters
from model.simulator import Block, Simulator
from model.solution import Solution
from model.solver import simulate

__all__ = [
    "Block", "Experiment", "Hold", "MeasuredDisplacement", "ParameterError", "ParameterSet",
    "RoadProfile", "Simulator", "Sine", "Solution", "load_parameters", "simulate",
]
