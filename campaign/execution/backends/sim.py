"""The `sim` backend: the simulated rig (daq/sim/) on a virtual bus of its own, reached
through the same host path as the real one."""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import can

from campaign.execution.backends import ManualStepHook
from campaign.execution.sim_options import SimOptions, realism_of
from campaign.planning.runs import ManualStep
from campaign.planning.spec import Campaign
from daq.bus import BusConfig
from daq.can_rig import CanRig
from daq.hal import Rig
from daq.sim import SimulatedRig


@dataclass(frozen=True)
class SimulatedHands:
    """The operator's hands at the simulated rig: fitting an accumulator."""

    sim: SimulatedRig

    def __call__(self, step: ManualStep) -> None:
        if step.action == "fit_accumulator":
            self.sim.change_accumulator(step.accumulator_l)


class SimulatedBackend:
    simulated = True
    """`--yes` may answer the manual steps; the simulated rig carries them out."""

    @staticmethod
    @contextmanager
    def connect(campaign: Campaign, sim_options: SimOptions | None,
                listeners: Sequence[can.Listener]) -> Iterator[tuple[Rig, ManualStepHook]]:
        options = sim_options or SimOptions(realism=realism_of(campaign))
        bus = BusConfig(interface="virtual", channel=f"regen-sim-{id(options):x}-{time.monotonic_ns()}")
        sim = SimulatedRig(bus, accumulator_l=campaign.rig.accumulators_l[0],
                           hidden_overrides=options.hidden_overrides, realism=options.realism,
                           sample_rate_hz=options.sim_rate_hz or campaign.sample_rate_hz, realtime=options.realtime)

        with sim:
            rig = CanRig.open(bus, name=f"{campaign.rig.name} (simulated)", limits=campaign.limits, listeners=listeners)
            try:
                yield rig, SimulatedHands(sim)
            finally:
                rig.close()
