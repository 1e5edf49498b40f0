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
only with the same campaign file, so a resumed archive never mixes two plans. Whoever
writes into the folder holds its lock (`locked`) first, so two `regen run` on one folder
cannot both write snapshots or runs.

A run the journal calls complete is trusted only once its file checks out
(`run_file_problem`): present, readable, complete and as long as planned. `regen status`
reports one that does not as damaged and `--resume` records it again, the damaged file
set aside in ``superseded/`` (never deleted).
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from campaign.planning.spec import sealed_campaign_text
from daq.atomic import write_atomic
from daq.runfile import RunFile, RunFileError

LENGTH_TOLERANCE = 0.01
"""A complete run may lack this fraction of its planned samples (frames lost at the end of
the record window leave no gap behind them) before its file is called short."""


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

        Both the finished name and the writer's ``.h5.partial`` (daq/runfile/) are moved,
        so the new attempt starts clean and the archive lists each run once. A name
        already taken in superseded/ gets a number: nothing there is ever replaced.
        """
        moved = []
        for path in sorted(self.root.glob(f"{run_id}.h5*")):
            suffix = path.name[len(run_id):]
            target = self.root / "superseded" / f"{run_id}-attempt{attempt}{suffix}"
            copy = 1
            while target.exists():
                copy += 1
                target = target.with_name(f"{run_id}-attempt{attempt}-{copy}{suffix}")
            target.parent.mkdir(exist_ok=True)
            moved.append(path.replace(target))
        return moved

    def plan_json(self) -> dict[str, Any]:
        """The plan snapshot; ArchiveError if it is damaged (emptied, cut, edited)."""
        try:
            plan = json.loads(self.plan_path.read_text(encoding="utf-8"))
            problem = _plan_shape_problem(plan)
        except ValueError as exc:  # not JSON, or not UTF-8
            problem = str(exc)
        if problem:
            raise ArchiveError(
                f"{self.plan_path} is damaged ({problem}); write it again from the archive's "
                f"own snapshots: regen plan {self.campaign_path} --params {self.parameters_path} --json {self.plan_path}"
            ) from None
        return plan

    def planned_run_ids(self) -> list[str]:
        return [run["run_id"] for run in self.plan_json()["runs"]]

    def run_file_problem(self, run_id: str) -> str:
        """What is wrong with the file of a run the journal calls complete, or ""."""
        planned = {run["run_id"]: run for run in self.plan_json()["runs"]}.get(run_id)
        path = self.run_path(run_id)
        if not path.exists():
            partial = path.with_name(path.name + ".partial")
            return f"its run file {path.name} is missing" + (f" ({partial.name} is there)" if partial.exists() else "")
        try:
            run = RunFile(path)
            state, n_samples, gaps = run.state, run.n_samples, run.gaps()
        except RunFileError as exc:
            return f"its run file is damaged: {exc}"
        if run.run_id != run_id:
            return f"{path.name} holds run {run.run_id!r}, not {run_id!r}"
        if state != "complete":
            return f"{path.name} is {state}, not complete"
        if planned is not None:
            expected = round(float(planned["record_s"]) * run.sample_rate_hz)
            found = n_samples + int(gaps["count"].sum())
            if not expected * (1 - LENGTH_TOLERANCE) <= found <= expected:
                return f"{path.name} spans {found} samples, the plan {expected}"
        return ""

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the folder's writer lock (flock on the folder; the kernel drops it when the
        process dies); ArchiveError if another process holds it."""
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.root, os.O_RDONLY)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ArchiveError(f"{self.root} is in use: another regen run is writing to this archive") from None
            yield
        finally:
            os.close(fd)


def _plan_shape_problem(plan: object) -> str:
    """What a plan snapshot lacks that status and --resume read, or ""."""
    runs = plan.get("runs") if isinstance(plan, dict) else None
    if not isinstance(runs, list):
        return "no list of runs"
    for number, run in enumerate(runs, start=1):
        if not (isinstance(run, dict) and isinstance(run.get("run_id"), str)
                and isinstance(run.get("record_s"), int | float)):
            return f"run {number} lacks its run_id or record_s"
    return ""


def nothing_recorded(root: str | Path) -> bool:
    """True where `root` is missing or an empty folder (a run refused before it wrote
    anything, for lack of disk space say): a ``--resume`` there has nothing to continue."""
    root = Path(root)
    return not root.exists() or (root.is_dir() and not any(root.iterdir()))


def check_empty(root: str | Path) -> None:
    """ArchiveError unless `root` is missing or an empty folder: a new archive goes there."""
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise ArchiveError(f"{root} is a file, not a folder; give a new --out folder")
    if root.exists() and any(root.iterdir()):
        raise ArchiveError(f"{root} is not empty; continue it with --resume, or give a new --out folder")


def start_folder(
    root: str | Path, campaign_file: Path, plan_json: dict[str, Any], parameters_toml: str
) -> CampaignFolder:
    """A new archive folder with its snapshots; refuses a folder that already holds files.

    `parameters_toml` is the prediction's parameter set as a file (``ParameterSet.to_toml()``).
    """
    folder = CampaignFolder(Path(root))
    check_empty(folder.root)
    folder.root.mkdir(parents=True, exist_ok=True)
    write_atomic(folder.parameters_path, parameters_toml)
    write_atomic(folder.plan_path, json.dumps(plan_json, indent=2) + "\n")
    write_atomic(folder.campaign_path, sealed_campaign_text(campaign_file.read_text(encoding="utf-8")))
    return folder


def resume_folder(root: str | Path, campaign_file: Path) -> CampaignFolder:
    """An archive folder to continue; refuses one started from a different campaign file."""
    folder = open_folder(root)
    folder.plan_json()
    if folder.campaign_path.read_text(encoding="utf-8") != sealed_campaign_text(campaign_file.read_text(encoding="utf-8")):
        raise ArchiveError(
            f"{campaign_file} differs from the campaign {folder.root} was started with ({folder.campaign_path}); "
            "resume with that file, or start a new --out folder"
        )
    return folder


def open_folder(root: str | Path) -> CampaignFolder:
    """An existing archive folder; ArchiveError if it is not one."""
    folder = CampaignFolder(Path(root))
    if not folder.root.is_dir():
        raise ArchiveError(f"{folder.root} is not a folder; give the --out folder of a regen run")
    for path in (folder.campaign_path, folder.plan_path):
        if not path.exists():
            raise ArchiveError(
                f"{folder.root} is not a campaign archive (no {path.name}); give the --out folder of a regen run"
            )
    return folder
