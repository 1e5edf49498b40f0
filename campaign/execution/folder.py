"""The archive folder of one campaign: where every file of it lives.

::

    ARCHIVE/
      campaign.toml        the campaign file as it was when the campaign started, less the
                           simulated rig's truth (sealed_campaign_text)
      plan.json            the plan, as `regen plan --json` writes it
      parameters.toml      the parameter set the predictions came from
      journal.jsonl        every run's state (campaign.execution.journal)
      <run_id>.h5          one run file per run (.h5.partial while written, or incomplete)
      superseded/          files of interrupted attempts that a later attempt redid

Snapshots are written atomically. A folder is started once; ``--resume`` continues it
only with the same campaign file, so a resumed archive never mixes two plans.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from campaign.planning.spec import sealed_campaign_text
from daq.atomic import write_atomic


class ArchiveError(RuntimeError):
    """An archive folder that cannot be started, resumed or read; says what to do instead."""


@dataclass(frozen=True)
class CampaignFolder:
    root: Path

    @property
    def campaign_path(self) -> Path:
        return self.root / "campaign.toml"

    @property
    def plan_path(self) -> Path:
        return self.root / "plan.json"

    @property
    def parameters_path(self) -> Path:
        return self.root / "parameters.toml"

    @property
    def journal_path(self) -> Path:
        return self.root / "journal.jsonl"

    def run_path(self, run_id: str) -> Path:
        return self.root / f"{run_id}.h5"

    def set_aside(self, run_id: str, attempt: int) -> list[Path]:
        """Move an earlier attempt's run files to superseded/ before redoing the run.

        Both the finished name and the writer's ``.h5.partial`` (daq/runfile.py) are moved,
        so the new attempt starts clean and the archive lists each run once.
        """
        moved = []
        for path in self.root.glob(f"{run_id}.h5*"):
            target = self.root / "superseded" / f"{run_id}-attempt{attempt}{path.name[len(run_id):]}"
            target.parent.mkdir(exist_ok=True)
            moved.append(path.replace(target))
        return moved

    def plan_json(self) -> dict[str, Any]:
        return json.loads(self.plan_path.read_text(encoding="utf-8"))

    def planned_run_ids(self) -> list[str]:
        return [run["run_id"] for run in self.plan_json()["runs"]]


def start_folder(
    root: str | Path, campaign_file: Path, plan_json: dict[str, Any], parameters_toml: str
) -> CampaignFolder:
    """A new archive folder with its snapshots; refuses a folder that already holds files.

    `parameters_toml` is the prediction's parameter set as a file (``ParameterSet.to_toml()``).
    """
    folder = CampaignFolder(Path(root))
    if folder.root.exists() and any(folder.root.iterdir()):
        raise ArchiveError(f"{folder.root} is not empty; continue it with --resume, or give a new --out folder")
    folder.root.mkdir(parents=True, exist_ok=True)
    write_atomic(folder.parameters_path, parameters_toml)
    write_atomic(folder.plan_path, json.dumps(plan_json, indent=2) + "\n")
    write_atomic(folder.campaign_path, sealed_campaign_text(campaign_file.read_text(encoding="utf-8")))
    return folder


def resume_folder(root: str | Path, campaign_file: Path) -> CampaignFolder:
    """An archive folder to continue; refuses one started from a different campaign file."""
    folder = open_folder(root)
    if folder.campaign_path.read_text(encoding="utf-8") != sealed_campaign_text(campaign_file.read_text(encoding="utf-8")):
        raise ArchiveError(
            f"{campaign_file} differs from the campaign {folder.root} was started with ({folder.campaign_path}); "
            "resume with that file, or start a new --out folder"
        )
    return folder


def open_folder(root: str | Path) -> CampaignFolder:
    """An existing archive folder; ArchiveError if it is not one."""
    folder = CampaignFolder(Path(root))
    for path in (folder.campaign_path, folder.plan_path):
        if not path.exists():
            raise ArchiveError(
                f"{folder.root} is not a campaign archive (no {path.name}); give the --out folder of a regen run"
            )
    return folder
