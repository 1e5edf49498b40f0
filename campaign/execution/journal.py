"""The journal of a campaign archive: every run's state, crash-safe, for ``--resume``.

An append-only file of JSON lines, one event each, fsync'd before ``start``/``finish``
return: ``{"event": "start", "run_id", "attempt", "time"}`` when a run begins and
``{"event": "finish", "run_id", "state", "reason", "time"}`` when it ends. A run's state
is the fold of its events: none = pending; a start without a finish = running, or, once
its writer is gone, incomplete (interrupted: Ctrl-C past the handler, crash, SIGKILL,
power loss). A power cut mid-append leaves at most a torn last line, which reading
ignores and the next writer cuts off.

One writer at a time: a writer holds an exclusive ``flock`` on the journal, which the
kernel releases when the process dies however it dies, so a reader can tell a live
campaign from an interrupted one.

The executor's loop::

    journal = Journal.open_writer(folder.journal_path)
    for entry in journal.pending(plan):          # manual steps and runs not yet complete
        ...
        journal.start(run.run_id)
        journal.finish(run.run_id, "complete")   # or "incomplete"/"failed", with a reason
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, BinaryIO, Literal

from campaign.planning.plan import Entry, Plan
from daq.atomic import fsync_directory

FinishState = Literal["complete", "incomplete", "failed"]
State = Literal["pending", "running", "complete", "damaged", "incomplete", "failed"]
"""damaged: complete in the journal, but its run file does not check out (CampaignFolder.run_file_problem)."""
FINISH_STATES = ("complete", "incomplete", "failed")
INTERRUPTED = "interrupted: started but never finished (crash, kill or power loss)"


class JournalError(RuntimeError):
    """A journal that cannot be used: busy, corrupt, or misused."""


@dataclass(frozen=True)
class RunRecord:
    run_id: str
    state: State = "pending"
    reason: str = ""
    attempts: int = 0
    started_at: str | None = None
    """ISO 8601 UTC, of the latest attempt."""
    finished_at: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _apply(record: RunRecord, event: dict[str, Any]) -> RunRecord:
    if event["event"] == "start":
        return replace(
            record,
            state="running",
            reason="",
            attempts=event["attempt"],
            started_at=event["time"],
            finished_at=None,
        )
    return replace(record, state=event["state"], reason=event["reason"], finished_at=event["time"])


def _parse(lines: list[bytes], path: Path) -> list[dict[str, Any]]:
    """The events; a torn (unterminated or unreadable) last line is dropped."""
    events = []
    for number, line in enumerate(lines, start=1):
        last = number == len(lines)
        try:
            event = json.loads(line)
        except ValueError:
            if last:
                break
            raise JournalError(f"{path}:{number}: unreadable journal line; the archive's journal is corrupt") from None
        if last and not line.endswith(b"\n"):
            break
        if problem := _event_problem(event):
            raise JournalError(f"{path}:{number}: journal line {problem}; the archive's journal is corrupt: "
                               "restore it from a backup, or start the campaign in a new --out folder")
        events.append(event)
    return events


EVENT_KEYS = {"start": ("run_id", "attempt", "time"), "finish": ("run_id", "state", "reason", "time")}


def _event_problem(event: object) -> str:
    """What a parsed line lacks to be a journal event, or ""."""
    if not isinstance(event, dict) or event.get("event") not in EVENT_KEYS:
        return "is not a start or finish event"
    missing = [key for key in EVENT_KEYS[event["event"]] if key not in event]
    if missing:
        return f"({event['event']}) lacks {', '.join(missing)}"
    if event["event"] == "start" and not isinstance(event["attempt"], int):
        return f"has attempt {event['attempt']!r}, not a whole number"
    if event["event"] == "finish" and event["state"] not in FINISH_STATES:
        return f"has finish state {event['state']!r}, not one of {', '.join(FINISH_STATES)}"
    return ""


def read_events(path: Path) -> list[dict[str, Any]]:
    return _parse(path.read_bytes().splitlines(keepends=True), path) if path.exists() else []


def fold(events: Iterable[dict[str, Any]]) -> dict[str, RunRecord]:
    records: dict[str, RunRecord] = {}
    for event in events:
        run_id = event["run_id"]
        records[run_id] = _apply(records.get(run_id, RunRecord(run_id)), event)
    return records


class Journal:
    """Run states of one archive. Readers use ``Journal(path)``; the executor ``open_writer``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: BinaryIO | None = None

    @classmethod
    def open_writer(cls, path: str | Path) -> Journal:
        """The journal for appending; JournalError if another process is writing it."""
        journal = cls(path)
        journal._file = _open_locked(journal.path)
        _cut_torn_tail(journal._file)
        return journal

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def records(self) -> dict[str, RunRecord]:
        """Every run the journal has seen, by run_id; a dead writer's running run is incomplete."""
        records = fold(read_events(self.path))
        if self._file is not None or self.writer_alive():
            return records
        return {run_id: _interrupted(record) for run_id, record in records.items()}

    def record(self, run_id: str) -> RunRecord:
        return self.records().get(run_id, RunRecord(run_id))

    def status(self, run_ids: Iterable[str]) -> list[RunRecord]:
        """One record per run, in the order given; runs never started are pending."""
        records = self.records()
        return [records.get(run_id, RunRecord(run_id)) for run_id in run_ids]

    def complete_run_ids(self) -> set[str]:
        return {run_id for run_id, record in self.records().items() if record.state == "complete"}

    def pending(self, plan: Plan) -> tuple[Entry, ...]:
        """What is left of the plan: every run not complete, each group's manual step first."""
        return plan.remaining(self.complete_run_ids())

    def start(self, run_id: str) -> int:
        """Record that a run begins; returns its attempt number (1 on the first)."""
        attempt = self.record(run_id).attempts + 1
        self._append({"event": "start", "run_id": run_id, "attempt": attempt, "time": _now()})
        return attempt

    def finish(self, run_id: str, state: FinishState, reason: str = "") -> None:
        """Record how a started run ended: complete, incomplete (kept, marked) or failed."""
        if state not in FINISH_STATES:
            raise JournalError(f"finish state must be one of {', '.join(FINISH_STATES)}, got {state!r}")
        if self.record(run_id).state != "running":
            raise JournalError(f"{run_id} was not started; call start({run_id!r}) first")
        self._append({"event": "finish", "run_id": run_id, "state": state, "reason": reason, "time": _now()})

    def writer_alive(self) -> bool:
        """Whether some process holds this journal open for writing."""
        if not self.path.exists():
            return False
        with self.path.open("rb") as probe:
            try:
                fcntl.flock(probe, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(probe, fcntl.LOCK_UN)
            return False

    def _append(self, event: dict[str, Any]) -> None:
        if self._file is None:
            raise JournalError(f"{self.path} is open read-only; use Journal.open_writer to record runs")
        self._file.write(json.dumps(event).encode() + b"\n")
        self._file.flush()
        os.fsync(self._file.fileno())


def _interrupted(record: RunRecord) -> RunRecord:
    return replace(record, state="incomplete", reason=INTERRUPTED) if record.state == "running" else record


def _open_locked(path: Path) -> BinaryIO:
    created = not path.exists()
    file = path.open("a+b")
    if not _lock_exclusive(file):
        file.close()
        raise JournalError(f"{path} is in use: another regen run is writing to this archive")
    if created:
        fsync_directory(path.parent)
    return file


def _lock_exclusive(file: BinaryIO, tries: int = 20, wait_s: float = 0.05) -> bool:
    """Take the writer's lock, waiting out a reader's brief probe (see writer_alive)."""
    for _ in range(tries):
        try:
            fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            time.sleep(wait_s)
    return False


def _cut_torn_tail(file: BinaryIO) -> None:
    """Drop a last line a power cut left unterminated, so the next event starts a line."""
    file.seek(0)
    data = file.read()
    end = data.rfind(b"\n") + 1
    if end != len(data):
        file.truncate(end)
        os.fsync(file.fileno())
