"""What the simulated rig does that the host side never sees: the `sim` backend's options,
and the rig's truth and realism from a campaign's [simulated_rig] table."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from campaign.planning.spec import Campaign, SimulatedRigConfig
from daq.adc import step
from daq.channels import CHANNELS
from daq.sim import Realism
from daq.sim.variants import draw_variant
from model import ParameterSet, load_parameters


@dataclass
class SimOptions:
    """What the simulated rig does that the host side never sees. None: as the
    campaign's [simulated_rig] says."""

    hidden_overrides: Mapping[str, float] = field(default_factory=dict)
    """Parameter values of the rig on top of the campaign's truth (file, variant, table)."""
    realism: Realism | None = None
    realtime: bool = False
    sim_rate_hz: float | None = None
    """Rate the simulated sensor node samples at; the campaign's rate by default."""
    rtol: float | None = None
    """The rig's integration tolerance; the campaign's simulated_rig.rtol by default."""


def rig_truth(cfg: SimulatedRigConfig) -> ParameterSet:
    """The simulated rig's own parameters: the truth file (or the packaged set), the random
    variant drawn with the seed over it, the [simulated_rig.truth] values over both."""
    truth = load_parameters(cfg.truth_file)
    if cfg.variant != "nominal":
        truth = truth.with_values(draw_variant(cfg.seed, structure=cfg.variant == "random-structural"),
                                  origin="simulated_rig.variant")
    return truth.with_values(cfg.truth_overrides, origin="simulated_rig.truth")


def realism_of(campaign: Campaign) -> Realism:
    """The campaign's [simulated_rig] table as the simulated sensor node's Realism."""
    cfg = campaign.simulated_rig
    return Realism(noise_std={c.name: cfg.noise_counts * step(c) for c in CHANNELS},
                   frame_loss=cfg.frame_loss, seed=cfg.seed)
