"""Archive glue for `regen diagnose --propose`: the diagnosis JSON's rivals as the design's
rivals (model/design/), the base campaign's feasible grid (campaign/planning/grid.py), and
the proposal as a campaign file's table (campaign/planning/proposal_file.py).

The base campaign is the archive's snapshot (ARCHIVE/campaign.toml, its truth sealed): the
rig, bus, limits and metadata the next runs keep, and the manual step's time that an
accumulator change costs.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from campaign.planning.grid import GridSpec, candidate_grid, feasible
from campaign.planning.predict import Predictor
from campaign.planning.proposal_file import proposed_campaign
from campaign.planning.spec import Campaign, load_campaign
from model.design.candidates import CandidateRun
from model.design.criterion import NoiseModel
from model.design.features import Rival
from model.design.greedy import Budget
from model.design.propose import INTERNAL_SENSORS, Proposal, propose
from model.parameters import ParameterSet

CAMPAIGN_SNAPSHOT = "campaign.toml"


class ProposalError(ValueError):
    """The diagnosis or the archive does not give what a design needs (the message says what)."""


@dataclass(frozen=True)
class Next:
    proposal: Proposal
    campaign: dict[str, Any]
    """The campaign file's table."""
    rivals: tuple[str, ...]
    grid: tuple[CandidateRun, ...]
    """The feasible candidates the proposal was chosen from."""


def rivals_from_json(payload: Mapping[str, Any], base: ParameterSet) -> tuple[list[Rival], NoiseModel, list[str]]:
    """The diagnosis JSON's ``rivals``: each as a Rival on the diagnosis's nominal set, the
    noise model, and the channels the rig measured."""
    section = payload.get("rivals")
    if not section:
        raise ProposalError("the diagnosis JSON has no 'rivals' (written before issue 22): run regen diagnose again")
    nominal = base.with_values(section["nominal_parameters"], origin="the diagnosis's nominal set")
    rivals = [Rival(m["cause"], nominal.with_values(m["values"], origin=f"rival {m['cause']}"), m["std"])
              for m in section["members"]]
    noise = NoiseModel(section["noise_std_si"], section["model_form_std_si"])
    return rivals, noise, list(section["measured_channels"])


def base_campaign(archive: Path) -> tuple[Campaign, dict[str, Any]]:
    """The archive's campaign snapshot, validated and as its raw table."""
    path = archive / CAMPAIGN_SNAPSHOT
    if not path.is_file():
        raise ProposalError(f"{archive} has no {CAMPAIGN_SNAPSHOT}: the next campaign takes its rig, limits and "
                            "manual-step time from the archive's campaign; record the archive with regen run")
    return load_campaign(path), tomllib.loads(path.read_text(encoding="utf-8"))


def next_campaign(payload: Mapping[str, Any], archive: Path, base_params: ParameterSet, plan_params: ParameterSet,
                  budget_min: float, spec: GridSpec = GridSpec(), precision: bool = True) -> Next:
    """The proposal for the diagnosis's rivals on the archive's rig, and its campaign table
    (precision: then the runs that shrink what the rivals leave poorly determined)."""
    rivals, noise, measured = rivals_from_json(payload, base_params)
    if len(rivals) < 2:
        raise ProposalError("the diagnosis left no rival explanations to separate (no confounded finding, and no "
                            "unclaimed candidate): there is nothing to design for")
    campaign, raw = base_campaign(archive)
    grid = feasible(candidate_grid(campaign, spec), campaign, Predictor(plan_params))
    if not grid:
        raise ProposalError("no candidate run of the grid passes the rig's limits: widen the grid or check [limits]")
    proposal = propose(rivals, grid, measured, noise, Budget(budget_min * 60.0, campaign.manual_step_s),
                       INTERNAL_SENSORS, precision)
    names = tuple(r.cause for r in rivals)
    table = proposed_campaign(raw, proposal, f"{campaign.name}-next",
                              f"Proposed by regen diagnose --propose to separate {', '.join(names)}")
    return Next(proposal, table, names, tuple(grid))
