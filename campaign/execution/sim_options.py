"""What the simulated rig does that the host side never sees: the `sim` backend's options."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from campaign.planning.spec import Campaign
from daq.adc import step
from daq.channels import CHANNELS
from daq.sim import Realism


@dataclass
class SimOptions:
    """What the simulated rig does that the host side never sees."""

    hidden_overrides: Mapping[str, float] = field(default_factory=dict)
    realism: Realism = field(default_factory=Realism)
    realtime: bool = False
    sim_rate_hz: float | None = None
    """Rate the simulated sensor node samples at; the campaign's rate by default."""


def realism_of(campaign: Campaign) -> Realism:
    """The campaign's [simulated_rig] table as the simulated sensor node's Realism."""
    cfg = campaign.simulated_rig
    return Realism(noise_std={c.name: cfg.noise_counts * step(c) for c in CHANNELS},
                   frame_loss=cfg.frame_loss, seed=cfg.seed)
