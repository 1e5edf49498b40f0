"""A raw trace of the rig bus: every frame, in both directions, timestamped, written by
python-can's own writers (docs/can-trace.md).

The host's link (daq/can_link.py) hands each frame it reads or sends to
`CanTrace.on_message_received`, which only puts it on a queue. A thread of its own,
`regen-can-trace`, drains the queue into the file, so the stream never waits for the
disk; a slow disk costs memory, never samples.

The format follows the extension (`TRACE_FORMATS`), through `can.Logger`. A name holding
`{run_id}` gives one file per run (`begin_run`/`end_run` switch files between two frames);
frames outside runs (connecting, manual steps) are then in no file. Any other name is one
file for the whole campaign. A trace is never overwritten: a name already taken gets the
next free part, `NAME.part2.blf`, `NAME.part3.blf`, ... (a resumed campaign, a repeated run).
"""

from __future__ import annotations

import queue
import string
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
from can.io.generic import MessageWriter
from can.io.mf4 import STD_DTYPE
from can.util import len2dlc

TRACE_FORMATS = {
    ".blf": "Vector binary logging format (CANalyzer, CANoe, asammdf)",
    ".asc": "Vector ASCII log (text)",
    ".log": "candump -L (SocketCAN can-utils, SavvyCAN)",
    ".mf4": "ASAM MDF4 bus logging (asammdf, CANape); written whole when the campaign ends",
    ".csv": "python-can CSV (no direction or CAN FD flags)",
}
RUN_ID_FIELD = "run_id"
TRACE_CHANNEL = 0
"""The channel every frame is logged on (1 in BLF and ASC, `can0` in candump logs)."""


class TraceError(ValueError):
    """A trace name that cannot be used, or a trace that could not be written."""


def check_trace_name(template: str | Path) -> None:
    """Raise TraceError unless `template` names a trace file regen can write."""
    text = str(template)
    suffix = Path(text).suffix.lower()
    if suffix not in TRACE_FORMATS:
        known = ", ".join(TRACE_FORMATS)
        raise TraceError(f"--can-trace {text}: unknown trace format {suffix or '(no extension)'!r}; end the name in one of {known}")
    try:
        fields = {name for _, name, _, _ in string.Formatter().parse(text) if name is not None}
    except ValueError as exc:
        raise TraceError(f"--can-trace {text}: {exc}; the only field a name may hold is {{{RUN_ID_FIELD}}}") from None
    if fields - {RUN_ID_FIELD}:
        raise TraceError(f"--can-trace {text}: unknown field(s) {sorted(fields - {RUN_ID_FIELD})}; "
                         f"the only field a name may hold is {{{RUN_ID_FIELD}}}")
    if not Path(text).parent.is_dir():
        raise TraceError(f"--can-trace {text}: folder {Path(text).parent} does not exist; create it first")


def free_part(path: Path) -> Path:
    """`path` if no file has that name, else the first free `STEM.partN.EXT` (N from 2)."""
    if not path.exists():
        return path
    n = 2
    while (candidate := path.with_name(f"{path.stem}.part{n}{path.suffix}")).exists():
        n += 1
    return candidate


@dataclass(frozen=True)
class _Switch:
    """Queued between two frames: from here on, frames go to `writer` (None: nowhere)."""

    writer: MessageWriter | None


_STOP = object()
BATCH_FRAMES = 4096
"""Frames the writer thread takes off the queue at most at once."""


class BatchedMF4Writer(can.MF4Writer):
    """python-can's MF4Writer, given many data frames per `extend`. Its own
    `on_message_received` extends the file one frame at a time, which asammdf makes
    slower the longer the file grows (too slow for 4,000 frames/s); the rows are the same."""

    def on_messages_received(self, frames: list[can.Message]) -> None:
        data = [frame for frame in frames if not (frame.is_error_frame or frame.is_remote_frame)]
        if len(data) < len(frames):  # none on the regen bus; python-can's own path for them
            for frame in frames:
                self.on_message_received(frame)
            return
        rows = np.zeros(len(data), dtype=STD_DTYPE)
        rows["CAN_DataFrame.BusChannel"] = TRACE_CHANNEL
        rows["CAN_DataFrame.ID"] = [frame.arbitration_id for frame in data]
        rows["CAN_DataFrame.IDE"] = [frame.is_extended_id for frame in data]
        rows["CAN_DataFrame.Dir"] = [0 if frame.is_rx else 1 for frame in data]
        rows["CAN_DataFrame.DataLength"] = [len(frame.data) for frame in data]
        rows["CAN_DataFrame.DLC"] = [len2dlc(frame.dlc) if frame.is_fd else frame.dlc for frame in data]
        rows["CAN_DataFrame.EDL"] = [frame.is_fd for frame in data]
        rows["CAN_DataFrame.BRS"] = [frame.is_fd and frame.bitrate_switch for frame in data]
        rows["CAN_DataFrame.ESI"] = [frame.is_fd and frame.error_state_indicator for frame in data]
        for row, frame in zip(rows["CAN_DataFrame.DataBytes"], data):
            row[: len(frame.data)] = frame.data
        stamps = np.array([frame.timestamp for frame in data])
        self.last_timestamp = max(self.last_timestamp, float(stamps.max()))
        self._mdf.extend(0, [(stamps - self._start_time, None), (rows, None)])


WRITERS: dict[str, type[MessageWriter]] = {".mf4": BatchedMF4Writer}
"""Where regen uses a writer of its own; every other format is can.Logger's choice."""


class CanTrace(can.Listener):
    """Frames to a trace file, written off the caller's thread. Close with `stop()`."""

    def __init__(self, template: str | Path):
        check_trace_name(template)
        self.template = str(template)
        self.per_run = f"{{{RUN_ID_FIELD}}}" in self.template
        self.paths: list[Path] = []
        """Every file this trace has written to, in order."""
        self.frames_written = 0
        self._queue: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._writer: MessageWriter | None = None
        self._error: BaseException | None = None
        self._campaign_path: Path | None = None
        if not self.per_run:
            self._campaign_path = self._switch_to(self.template)
        self._thread = threading.Thread(target=self._drain, name="regen-can-trace", daemon=True)
        self._thread.start()

    @property
    def path(self) -> Path | None:
        """The campaign's trace file (None when there is one per run)."""
        return self._campaign_path

    @property
    def pending(self) -> int:
        """Frames queued and not yet written (the memory a slow disk costs)."""
        return self._queue.qsize()

    def on_message_received(self, msg: can.Message) -> None:
        """Called by the link for every frame, from its threads: queue it, nothing more."""
        self._queue.put(msg)

    def begin_run(self, run_id: str) -> Path:
        """The file the run's frames go to; per run, frames go to a new one from now on."""
        if not self.per_run:
            return self.path  # type: ignore[return-value]
        return self._switch_to(self.template.replace(f"{{{RUN_ID_FIELD}}}", run_id))

    def end_run(self) -> None:
        """Per run: the run's file is closed; frames from now on go nowhere until the next run."""
        if self.per_run:
            self._queue.put(_Switch(None))

    def stop(self) -> None:
        """Write what is queued, close the file; raises TraceError if writing failed."""
        self._queue.put(_STOP)
        self._thread.join()
        if self._error is not None:
            raise TraceError(f"CAN trace {self.paths[-1] if self.paths else self.template}: writing failed: "
                             f"{self._error}") from self._error

    def _switch_to(self, name: str) -> Path:
        """Create the file now (so a bad one fails here), write to it from the next frame."""
        path = free_part(Path(name))
        try:
            writer = WRITERS[path.suffix.lower()](path) if path.suffix.lower() in WRITERS else can.Logger(path)
        except (OSError, ValueError, NotImplementedError) as exc:
            raise TraceError(f"CAN trace {path}: cannot write it: {exc}") from exc
        self.paths.append(path)
        self._queue.put(_Switch(writer))
        return path

    def _drain(self) -> None:
        frames: list[can.Message] = []
        while True:
            item = self._queue.get()
            while isinstance(item, can.Message) and len(frames) < BATCH_FRAMES:
                frames.append(item)
                item = self._queue.get() if not self._queue.empty() else None
            self._write(frames)
            frames = []
            if isinstance(item, can.Message):
                frames.append(item)
            elif isinstance(item, _Switch):
                self._close_writer()
                self._writer = item.writer
            elif item is _STOP:
                break
        self._close_writer()

    def _write(self, frames: list[can.Message]) -> None:
        if self._writer is None or self._error is not None or not frames:
            return
        for frame in frames:
            frame.channel = TRACE_CHANNEL
        try:
            if isinstance(self._writer, BatchedMF4Writer):
                self._writer.on_messages_received(frames)
            else:
                for frame in frames:
                    self._writer.on_message_received(frame)
            self.frames_written += len(frames)
        except Exception as exc:  # reported by stop(); the stream goes on
            self._error = exc

    def _close_writer(self) -> None:
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.stop()
        except Exception as exc:
            self._error = self._error or exc


def open_traces(templates: Sequence[str | Path]) -> list[CanTrace]:
    """One CanTrace per name, every name checked before any file is created."""
    for template in templates:
        check_trace_name(template)
    traces: list[CanTrace] = []
    try:
        for template in templates:
            traces.append(CanTrace(template))
    except TraceError:
        stop_traces(traces)
        raise
    return traces


def stop_traces(traces: Sequence[CanTrace]) -> list[str]:
    """Stop every trace; what failed, one line each."""
    problems = []
    for trace in traces:
        try:
            trace.stop()
        except TraceError as exc:
            problems.append(str(exc))
    return problems
