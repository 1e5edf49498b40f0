"""The `can` backend: the real rig's nodes on the campaign's bus (its `[bus]` table)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import can

from campaign.execution.sim_options import SimOptions
from campaign.planning.runs import ManualStep
from campaign.planning.spec import Campaign
from daq.can_rig import CanRig
from daq.hal import Rig


class OperatorsHands:
    """At the real rig the operator does every manual step; the run file says nothing of the rig."""

    rig_record = None

    def manual_step(self, step: ManualStep) -> None:
        """Done by the person at the rig, who confirmed it."""

    def recording(self, run_id: str) -> None:
        """Nothing to prepare."""


class CanBackend:
    simulated = False
    """The person at the rig performs and confirms every manual step."""

    @staticmethod
    @contextmanager
    def connect(campaign: Campaign, sim_options: SimOptions | None,
                listeners: Sequence[can.Listener]) -> Iterator[tuple[Rig, OperatorsHands]]:
        """`sim_options` do not apply to a real rig and are ignored."""
        rig = CanRig.open(campaign.bus, name=campaign.rig.name, limits=campaign.limits, listeners=listeners)
        try:
            yield rig, OperatorsHands()
        finally:
            rig.close()
