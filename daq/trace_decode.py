"""A raw CAN trace read back through daq/regen.dbc (`regen trace decode`, docs/can-trace.md):
every frame decoded, a count per message and direction, sequence-counter gaps, bus load.

Any trace python-can reads (`can.LogReader`: .blf, .asc, .log, .mf4, .csv, ...) will do,
whoever wrote it. Two counters run in sequence on the bus:

- SENSOR_DATA's `sample_index` advances by the frame's `n_samples`; a jump ahead is a gap
  of that many samples; an index back to 0 is a new acquisition (START); any other step
  back is reported as out of order;
- every `*_HEARTBEAT`'s `counter` advances by one, modulo 256; a jump is that many frames
  missing from the trace.

Bus load is the frames' time on the wire over the trace's span, at the protocol's bit
rates (docs/can-protocol.md, "Bus load"), unstuffed and with worst-case stuffing. A
simulated rig runs faster than real time, so its traces show more load than the rig's.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import can
import numpy as np

from daq import busload
from daq.can_trace import TRACE_FORMATS
from daq.codec import SENSOR_DATA, BadFrame, Codec, numeric

HEARTBEAT_SUFFIX = "_HEARTBEAT"
WRITTEN_FORMATS = ", ".join(list(TRACE_FORMATS)[:-1]) + f" or {list(TRACE_FORMATS)[-1]}"
"""The formats regen run --can-trace writes, as an error names them: .blf, ... or .csv."""
COUNTER_MODULUS = 256
CLASSIC_FRAME_BITS = 47
"""SOF to the interframe space of a classic base-format frame, without its data."""


class TraceReadError(ValueError):
    """A file python-can cannot read as a CAN trace."""


@dataclass(frozen=True)
class MessageCount:
    name: str
    frame_id: int
    received: int
    sent: int


@dataclass(frozen=True)
class SequenceGap:
    message: str
    t_s: float
    """Time from the trace's first frame."""
    expected: int
    got: int
    missing: int
    """Samples (SENSOR_DATA) or frames (heartbeats) missing before `got`; < 0: out of order."""
    unit: str


@dataclass
class TraceSummary:
    path: str
    frames: int
    duration_s: float
    messages: list[MessageCount]
    undecodable: int
    undecodable_examples: list[str]
    gaps: list[SequenceGap]
    acquisitions: int
    """SENSOR_DATA streams seen (each starting at sample 0)."""
    bitrate: float
    data_bitrate: float
    bus_load_unstuffed: float | None
    bus_load_worst_case: float | None
    """None when the trace spans no time (fewer than two frames)."""
    frames_per_s: float | None

    def as_json(self) -> dict:
        return asdict(self)


def read_frames(path: str | Path) -> Iterator[can.Message]:
    """The trace's frames in file order; raises TraceReadError for a file python-can cannot read."""
    path = Path(path)
    if not path.is_file():
        raise TraceReadError(f"{path}: no such file; give a trace written by regen run --can-trace")
    try:
        reader = can.LogReader(path)
    except (ValueError, NotImplementedError) as exc:
        raise TraceReadError(f"{path}: {exc}; give a {WRITTEN_FORMATS} trace") from None
    try:
        yield from reader
    except Exception as exc:  # any reader's parse error, named with the file
        raise TraceReadError(f"{path}: not a readable {path.suffix} trace: {exc}") from None
    finally:
        reader.stop()


def describe(frame: can.Message, t0_s: float, codec: Codec) -> str:
    """One line: time from the trace's start, direction, id, message name and signals."""
    head = f"{frame.timestamp - t0_s:12.6f} {'Rx' if frame.is_rx else 'Tx'} {frame.arbitration_id:03X}"
    if frame.is_error_frame:
        return f"{head} error frame"
    try:
        decoded = codec.decode(frame)
    except BadFrame as exc:
        return f"{head} ? {exc}"
    signals = " ".join(f"{name}={_value(value)}" for name, value in decoded.signals.items())
    return f"{head} {decoded.name} {signals}"


def decoded_lines(path: str | Path, codec: Codec | None = None) -> Iterator[str]:
    """Every frame of the trace as `describe` prints it."""
    codec = codec or Codec()
    t0_s: float | None = None
    for frame in read_frames(path):
        t0_s = frame.timestamp if t0_s is None else t0_s
        yield describe(frame, t0_s, codec)


def summarize(path: str | Path, bitrate: float = 1_000_000, data_bitrate: float = 5_000_000,
              codec: Codec | None = None) -> TraceSummary:
    """Counts, sequence gaps and bus load of a trace (see the module's docstring)."""
    codec = codec or Codec()
    tally = _Tally(codec, bitrate, data_bitrate)
    for frame in read_frames(path):
        tally.add(frame)
    return tally.summary(str(path))


class _Tally:
    def __init__(self, codec: Codec, bitrate: float, data_bitrate: float):
        self.codec, self.bitrate, self.data_bitrate = codec, bitrate, data_bitrate
        self.names = {message.frame_id: message.name for message in codec.database.messages}
        self.directions: Counter[tuple[int, bool]] = Counter()
        self.frames = 0
        self.undecodable: list[str] = []
        self.t0_s: float | None = None
        self.t_end_s = 0.0
        self.wire_s = np.zeros(2)
        """Time on the wire: unstuffed, worst case."""
        self.sensor_times: list[float] = []
        self.sensor_payloads: list[bytes] = []
        self.counters: dict[str, int] = {}
        self.gaps: list[SequenceGap] = []

    def add(self, frame: can.Message) -> None:
        self.frames += 1
        self.t0_s = frame.timestamp if self.t0_s is None else self.t0_s
        self.t_end_s = max(self.t_end_s, frame.timestamp)
        self.wire_s += _wire_s(frame, self.bitrate, self.data_bitrate)
        self.directions[(frame.arbitration_id, frame.is_rx)] += 1
        if frame.is_error_frame:
            return
        if frame.arbitration_id == self.codec.sensor.frame_id and len(frame.data) == self.codec.sensor.length:
            self.sensor_times.append(frame.timestamp - self.t0_s)
            self.sensor_payloads.append(bytes(frame.data))
            return
        try:
            decoded = self.codec.decode(frame)
        except BadFrame as exc:
            self.undecodable.append(f"{frame.timestamp - self.t0_s:.6f} s, id 0x{frame.arbitration_id:X}: {exc}")
            return
        if decoded.name.endswith(HEARTBEAT_SUFFIX):
            self._counter(decoded.name, int(numeric(decoded.signals)["counter"]), frame.timestamp - self.t0_s)

    def _counter(self, name: str, counter: int, t_s: float) -> None:
        previous = self.counters.get(name)
        self.counters[name] = counter
        if previous is None:
            return
        expected = (previous + 1) % COUNTER_MODULUS
        if counter != expected:
            missing = (counter - expected) % COUNTER_MODULUS
            self.gaps.append(SequenceGap(name, t_s, expected, counter, missing, "frames"))

    def _sensor_gaps(self) -> int:
        """SENSOR_DATA sample_index gaps into self.gaps; returns the acquisitions seen."""
        if not self.sensor_payloads:
            return 0
        rows = np.frombuffer(b"".join(self.sensor_payloads), dtype=np.uint8).reshape(len(self.sensor_payloads), -1)
        first, sizes, _ = self.codec.sensor.unpack(rows)
        acquisitions = 1
        for k in range(1, len(first)):
            expected, got = int(first[k - 1] + sizes[k - 1]), int(first[k])
            if got == 0:
                acquisitions += 1
            elif got != expected:
                self.gaps.append(SequenceGap(SENSOR_DATA, self.sensor_times[k], expected, got, got - expected, "samples"))
        return acquisitions

    def summary(self, path: str) -> TraceSummary:
        acquisitions = self._sensor_gaps()
        self.gaps.sort(key=lambda gap: gap.t_s)
        span_s = self.t_end_s - self.t0_s if self.t0_s is not None else 0.0
        ids = sorted({frame_id for frame_id, _ in self.directions})
        messages = [MessageCount(self.names.get(i, f"unknown 0x{i:X}"), i, self.directions[(i, True)],
                                 self.directions[(i, False)]) for i in ids]
        loads = self.wire_s / span_s if span_s > 0 else [None, None]
        return TraceSummary(
            path=path, frames=self.frames, duration_s=span_s, messages=messages,
            undecodable=len(self.undecodable), undecodable_examples=self.undecodable[:10], gaps=self.gaps,
            acquisitions=acquisitions, bitrate=self.bitrate, data_bitrate=self.data_bitrate,
            bus_load_unstuffed=None if loads[0] is None else float(loads[0]),
            bus_load_worst_case=None if loads[1] is None else float(loads[1]),
            frames_per_s=self.frames / span_s if span_s > 0 else None,
        )


def _wire_s(frame: can.Message, bitrate: float, data_bitrate: float) -> np.ndarray:
    """A frame's time on the wire, unstuffed and worst case: CAN FD with bit-rate switch
    (busload.py), or a classic base frame at the arbitration rate."""
    n = len(frame.data)
    if frame.is_fd:
        plain, worst = busload.unstuffed_bits(n), busload.worst_case_bits(n)
        return np.array([plain.duration_s(bitrate, data_bitrate), worst.duration_s(bitrate, data_bitrate)])
    bits = CLASSIC_FRAME_BITS + 8 * n
    return np.array([bits, bits + (34 + 8 * n - 1) // 4]) / bitrate


def _value(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)
