"""The simulated rig: CAN nodes over model.Simulator on a python-can bus (docs/can-protocol.md)."""

from daq.sim.realism import Realism
from daq.sim.rig import SimulatedRig

__all__ = ["Realism", "SimulatedRig"]
