"""The `sim` backend: the simulated rig (daq/sim/) on a virtual bus of its own, reached
through the same host path as the real one."""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import can

from campaign.execution.sim_options import SimOptions, realism_of, rig_truth
from campaign.planning.runs import ManualStep
from campaign.planning.spec import Campaign
from daq.bus import BusConfig
from daq.can_rig import CanRig
from daq.hal import Rig
from daq.sim import SimulatedRig


@dataclass(frozen=True)
class SimulatedHands:
    """What the simulated rig does itself: fit an accumulator at a manual step, seed a
    recording's noise by its run id, and say in the run file that it was simulated."""

    sim: SimulatedRig
    rig_record: dict[str, object]
    """What the run file says of the rig: that it was simulated, its variant and seed; never its values."""

    def manual_step(self, step: ManualStep) -> None:
        if step.action == "fit_accumulator" and step.accumulator_l is not None:
            self.sim.change_accumulator(step.accumulator_l)

    def recording(self, run_id: str) -> None:
        self.sim.name_next_recording(run_id)


class SimulatedBackend:
    simulated = True
    """`--yes` may answer the manual steps; the simulated rig carries them out."""

    @staticmethod
    @contextmanager
    def connect(campaign: Campaign, sim_options: SimOptions | None,
                listeners: Sequence[can.Listener]) -> Iterator[tuple[Rig, SimulatedHands]]:
        options = sim_options or SimOptions()
        cfg = campaign.simulated_rig
        bus = BusConfig(interface="virtual", channel=f"regen-sim-{id(options):x}-{time.monotonic_ns()}")
        sim = SimulatedRig(bus, accumulator_l=campaign.rig.accumulators_l[0], parameters=rig_truth(cfg),
                           hidden_overrides=options.hidden_overrides, realism=options.realism or realism_of(campaign),
                           sample_rate_hz=options.sim_rate_hz or campaign.sample_rate_hz, realtime=options.realtime,
                           rtol=options.rtol or cfg.rtol)
        with sim:
            rig = CanRig.open(bus, name=f"{campaign.rig.name} (simulated)", limits=campaign.limits, listeners=listeners)
            try:
                yield rig, SimulatedHands(sim, {"simulated": True, "variant": cfg.variant, "seed": cfg.seed})
            finally:
                rig.close()
