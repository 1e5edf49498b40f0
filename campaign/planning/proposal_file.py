"""A proposal (model/design/) written as a campaign file that `regen plan` and `regen run`
take as it is: the base campaign's rig, bus, limits, simulated rig and metadata, and one
block per proposed run with a ``why`` note (the pairs it separates, each rival's predicted
outcome, the separation in noise units).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from campaign.planning.grid import planned_run
from daq.atomic import write_atomic
from model.design.propose import Proposal, ProposedRun
from model.units import rad_s_to_rpm
from model.vocabulary import shown


def proposed_campaign(base: Mapping[str, Any], proposal: Proposal, name: str, description: str) -> dict[str, Any]:
    """The campaign file's table: the base's settings, the proposed runs as blocks."""
    kept = {k: v for k, v in base.items() if k not in ("name", "description", "blocks")}
    blocks = [_block(k, r) for k, r in enumerate(proposal.runs, start=1)]
    return {"name": name, "description": description, **kept, "blocks": blocks}


def write_campaign(path: Path, table: Mapping[str, Any], header: str) -> None:
    """Whole or nothing, with a comment header."""
    comments = "".join(f"# {line}\n" for line in header.splitlines())
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, comments + "\n" + tomli_w.dumps(dict(table)))


def _block(k: int, proposed: ProposedRun) -> dict[str, Any]:
    c = proposed.run
    block: dict[str, Any] = {"name": f"proposed-{k}-{planned_run(c).run_id}", "kind": c.kind,
                             "description": _description(proposed), "why": why(proposed)}
    if c.kind == "offline_generator":
        assert c.drive_speed_rad_s is not None and c.load_ohm is not None
        block |= {"drive_speed_rpm": [round(rad_s_to_rpm(c.drive_speed_rad_s), 6)], "load_ohm": [c.load_ohm]}
        return block | {"settle_s": c.settle_s, "record_s": c.record_s}
    block["excitations"] = [{"frequency_hz": c.frequency_hz, "amplitude_m": c.amplitude_m}]
    if c.kind == "sweep":
        block["load_ohm"] = [c.load_ohm]
    return block | {"accumulator_l": [c.accumulator_l], "rest_s": c.rest_s, "settle_s": c.settle_s,
                    "record_s": c.record_s}


def _description(proposed: ProposedRun) -> str:
    best = max(proposed.separation, key=lambda p: proposed.separation[p])
    return f"{best[0]} vs {best[1]}: {proposed.separation[best]:.1f} noise units apart on this run alone"


def why(proposed: ProposedRun) -> str:
    """Which pairs the run separates, each rival's predicted outcome, the separation."""
    parts = []
    for pair, sep in sorted(proposed.separation.items(), key=lambda kv: -kv[1]):
        channel = proposed.decisive[pair]
        outcomes = ", ".join(f"{r} {shown(channel, proposed.outcomes[r][channel], digits=4)}" for r in pair)
        parts.append(f"{pair[0]} vs {pair[1]}: separation {sep:.1f} noise units, most in {channel} "
                     f"(predicted mean over the record: {outcomes})")
    narrowed = {name: share for name, share in proposed.narrows.items() if share >= 0.01}
    if narrowed:
        parts.append("it removes " + ", ".join(f"{share:.0%} of the variance of {name}" for name, share in narrowed.items()))
    return f"{proposed.run.label()}. " + "; ".join(parts) + "."

