"""Frames <-> values for the regen CAN protocol: `daq/regen.dbc`, docs/can-protocol.md.

Commands, status and heartbeats go through cantools, one frame at a time, with every
value checked against the DBC's range on the way out and on the way in. The sensor
stream (SENSOR_DATA, 3333 frames/s) is packed and unpacked many frames at once with
numpy; its bit layout is read from the same DBC, so the file stays the one definition.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources

import can
import cantools
import numpy as np
from cantools.database.can import Database, Message, Signal
from cantools.database.namedsignalvalue import NamedSignalValue

from daq.channels import CHANNEL_NAMES

SENSOR_DATA = "SENSOR_DATA"
SignalValue = int | float | str | NamedSignalValue
"""A signal's value as cantools has it: a number, or a value-table choice (its name going out,
a NamedSignalValue coming in)."""


class BadFrame(ValueError):
    """A frame that must not be used as data: reported, never recorded."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind
        """`malformed` (unknown id, wrong length, undecodable) or `out_of_range`."""


@dataclass(frozen=True)
class Decoded:
    name: str
    signals: dict[str, SignalValue]


def numeric(signals: Mapping[str, SignalValue]) -> dict[str, float]:
    """The signals that are numbers, the value-table choices left out."""
    return {name: value for name, value in signals.items() if isinstance(value, int | float)}


def load_database() -> Database:
    """The packaged DBC."""
    with resources.as_file(resources.files("daq") / "regen.dbc") as path:
        database = cantools.database.load_file(path)
    if not isinstance(database, Database):
        raise TypeError(f"daq/regen.dbc: read as {type(database).__name__}, not a CAN database")
    return database


class Codec:
    """Encode and decode the protocol's frames by message name."""

    def __init__(self, database: Database | None = None):
        self.database = database or load_database()
        self._by_id = {m.frame_id: m for m in self.database.messages}
        self.sensor = SensorFrameLayout.from_message(self.database.get_message_by_name(SENSOR_DATA))

    def frame_id(self, name: str) -> int:
        return self.database.get_message_by_name(name).frame_id

    def encode(self, name: str, **signals: SignalValue) -> can.Message:
        """A CAN FD frame (with bit-rate switch); raises ValueError naming a bad signal.

        Signals not given (fields a command does not use) are sent as 0, or as their
        minimum where 0 lies outside their range.
        """
        message = self.database.get_message_by_name(name)
        for signal in message.signals:
            if signal.name not in signals:
                signals[signal.name] = _unused_value(signal)
        try:
            data = message.encode(signals, strict=True)
        except cantools.database.EncodeError as exc:
            raise ValueError(f"{name}: {exc}") from exc
        return can.Message(arbitration_id=message.frame_id, data=data, is_fd=True,
                           bitrate_switch=True, is_extended_id=False)

    def encode_measurement(self, name: str, **signals: SignalValue) -> can.Message:
        """Like encode, but numbers beyond a field's range saturate at it, as a sensor does."""
        message = self.database.get_message_by_name(name)
        for signal in message.signals:
            value = signals.get(signal.name)
            if isinstance(value, float):
                signals[signal.name] = _saturated(value, signal.minimum, signal.maximum)
        return self.encode(name, **signals)

    def decode(self, frame: can.Message) -> Decoded:
        """Signals of a frame (enumerations as cantools NamedSignalValue); raises BadFrame."""
        message = self._by_id.get(frame.arbitration_id)
        if message is None or frame.is_extended_id:
            raise BadFrame("malformed", f"unknown frame id 0x{frame.arbitration_id:X}")
        if len(frame.data) != message.length:
            raise BadFrame("malformed", f"{message.name}: {len(frame.data)} data bytes, the DBC says {message.length}")
        try:
            signals = message.decode(bytes(frame.data), decode_choices=True, allow_excess=False)
        except (cantools.database.DecodeError, ValueError) as exc:
            raise BadFrame("malformed", f"{message.name}: {exc}") from exc
        if not isinstance(signals, dict):
            raise BadFrame("malformed", f"{message.name}: a container frame, which the protocol does not use")
        _check_ranges(message, signals)
        return Decoded(message.name, signals)


def _unused_value(signal: Signal) -> float:
    if signal.choices is not None:
        return min(signal.choices)
    return max(0.0, signal.minimum) if signal.minimum is not None else 0.0


def _saturated(value: float, low: float | None, high: float | None) -> float:
    """value held within [low, high], either bound absent where the DBC gives none."""
    if low is not None:
        value = max(value, low)
    return value if high is None else min(value, high)


def _check_ranges(message: Message, signals: Mapping[str, SignalValue]) -> None:
    for signal in message.signals:
        value = signals[signal.name]
        if signal.choices is not None:
            if not isinstance(value, NamedSignalValue):
                raise BadFrame("out_of_range", f"{message.name}.{signal.name} = {value}: not one of its DBC values")
            continue
        if not isinstance(value, int | float):
            raise BadFrame("out_of_range", f"{message.name}.{signal.name} = {value}: not a number")
        low, high = signal.minimum, signal.maximum
        if (low is not None and value < low) or (high is not None and value > high):
            raise BadFrame("out_of_range", f"{message.name}.{signal.name} = {value} outside [{low}, {high}]")


@dataclass(frozen=True, eq=False)
class SensorFrameLayout:
    """Where SENSOR_DATA keeps its fields: sample_index, n_samples, then the counts.

    Counts are ordered sample by sample, each sample holding every channel in the order
    of daq/channels.py. All fields are unsigned little-endian (Intel) integers; a frame
    is read as 64-bit little-endian words, each field within one word or spilling into
    the next.
    """

    frame_id: int
    length: int
    samples_per_frame: int
    word: np.ndarray
    """Per field, the word holding its lowest bit."""
    shift: np.ndarray
    """Per field, that bit's position in the word."""
    spills: np.ndarray
    """Per field, whether it continues into the next word."""
    mask: np.ndarray
    spill_shift: np.ndarray
    """64 - shift where a field spills (0 elsewhere, where the result is unused)."""
    starting_in: tuple[np.ndarray, ...]
    """Per word, the fields whose lowest bit it holds."""
    spilling_into: tuple[np.ndarray, ...]
    """Per word, the fields spilling into it from the word before."""

    @classmethod
    def from_message(cls, message: Message) -> SensorFrameLayout:
        if message.length % 8:
            raise ValueError(f"regen.dbc: {message.name} must be a whole number of 64-bit words long")
        samples_per_frame_max = message.get_signal_by_name("n_samples").maximum
        if samples_per_frame_max is None:
            raise ValueError(f"regen.dbc: {message.name}.n_samples needs a maximum (the samples in one frame)")
        samples_per_frame = int(samples_per_frame_max)
        names = ["sample_index", "n_samples"]
        names += [f"s{k}_{channel}_counts" for k in range(samples_per_frame) for channel in CHANNEL_NAMES]
        starts, lengths = np.array([_unsigned_field(message, name) for name in names]).T
        word, shift = starts // 64, starts % 64
        spills = shift + lengths > 64
        words = range(message.length // 8)
        return cls(message.frame_id, message.length, samples_per_frame, word, shift.astype(np.uint64), spills,
                   ((np.uint64(1) << lengths.astype(np.uint64)) - np.uint64(1)).astype(np.uint64),
                   np.where(spills, 64 - shift, 0).astype(np.uint64),
                   tuple(np.flatnonzero(word == w) for w in words),
                   tuple(np.flatnonzero(spills & (word == w - 1)) for w in words))

    def pack(self, sample_index: np.ndarray, n_samples: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """Frames as rows of bytes, shape (n, length), from counts (n, samples, channels)."""
        n = len(sample_index)
        values = np.column_stack([sample_index, n_samples, counts.reshape(n, -1)]).astype(np.uint64) & self.mask
        low = values << self.shift
        high = values >> self.spill_shift
        words = np.zeros((n, self.length // 8), dtype=np.uint64)
        for w, (starting, spilling) in enumerate(zip(self.starting_in, self.spilling_into)):
            words[:, w] = low[:, starting].sum(axis=1) + high[:, spilling].sum(axis=1)
        return words.astype("<u8").view(np.uint8).reshape(n, self.length)

    def unpack(self, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sample_index (n,), n_samples (n,), counts (n, samples, channels)) from rows of bytes."""
        words = np.ascontiguousarray(frames).view("<u8")
        low = words[:, self.word] >> self.shift
        high = np.where(self.spills, words[:, np.minimum(self.word + 1, words.shape[1] - 1)] << self.spill_shift,
                        np.uint64(0))
        values = ((low | high) & self.mask).astype(np.int64)
        counts = values[:, 2:].reshape(len(frames), self.samples_per_frame, len(CHANNEL_NAMES))
        return values[:, 0], values[:, 1], counts


def _unsigned_field(message: Message, name: str) -> tuple[int, int]:
    try:
        signal = message.get_signal_by_name(name)
    except KeyError:
        raise ValueError(f"regen.dbc: {message.name} lacks signal {name}; it must carry every channel of daq/channels.py") from None
    if signal.is_signed or signal.byte_order != "little_endian" or signal.scale != 1 or signal.offset != 0:
        raise ValueError(f"regen.dbc: {message.name}.{name} must be an unsigned, unscaled Intel field")
    return signal.start, signal.length
