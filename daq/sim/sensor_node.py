"""The simulated 14-bit DAQ node (docs/can-protocol.md, "Sensor stream").

START(rate_hz) samples every channel at rate_hz (a divisor of the ADC's base rate),
numbering samples from 0, and sends them three to a SENSOR_DATA frame; STOP (the safe
state) sends what is left in a last, shorter frame. Each START begins a recording: the
measurement's random generator is seeded afresh from the realism's seed and the
recording's key (`next_key`, else the count of recordings), and `on_start` tells the rig. Measurement realism and frame loss
come from daq/sim/realism.py; lost frames are remembered in `lost` as (first sample,
samples) so tests can hold the host's gaps against them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import can
import numpy as np

from daq.channels import CHANNEL_NAMES
from daq.codec import Codec
from daq.hal import CommandResult, SensorState
from daq.sim.node import Node
from daq.sim.realism import Measurement, Realism

TruthSink = Callable[[int, Mapping[str, np.ndarray]], None]
"""Receives (first sample, true values of every channel) for each stretch sampled."""


class SensorNode(Node):
    prefix = "SENSOR"
    safe_commands = frozenset({"STOP"})

    def __init__(self, codec: Codec, base_rate_hz: float, realism: Realism, truth_sink: TruthSink | None = None,
                 on_start: Callable[[], None] = lambda: None):
        super().__init__(codec)
        self.base_rate_hz = base_rate_hz
        self.realism = realism
        self.measurement = Measurement(realism)
        self.truth_sink = truth_sink
        self.on_start = on_start
        self.next_key: str | None = None
        """The next recording's key (the run id); None: 'recording-<n>'."""
        self.recordings = 0
        self.rate_hz = 0
        self.samples_streamed = 0
        self.lost: list[tuple[int, int]] = []
        self.outbox: list[can.Message] = []
        self._decimation = 1
        self._skip = 0
        """Base-rate samples to skip before the next one taken."""
        self._pending = np.zeros((0, len(CHANNEL_NAMES)), dtype=np.int64)
        self._pending_first = 0

    @property
    def state(self) -> str:
        return (SensorState.STREAMING if self.rate_hz else SensorState.IDLE).name

    def execute(self, command: str, signals: Mapping[str, float]) -> CommandResult:
        if command == "STOP":
            self.go_safe()
        elif command == "START":
            if self.rate_hz:
                return CommandResult.REJECTED_STATE
            rate = int(signals["rate_hz"])
            if self.base_rate_hz % rate:
                return CommandResult.REJECTED_RANGE
            self._begin(rate)
        else:
            return CommandResult.UNKNOWN_COMMAND
        return CommandResult.ACCEPTED

    def go_safe(self) -> None:
        if self.rate_hz:
            self._send(self._pending, self._pending_first)
            self._pending = self._pending[:0]
            self.rate_hz = 0

    def publish(self, true_values: Mapping[str, np.ndarray]) -> None:
        """Sample one simulator block (base rate) if streaming; whole frames go to the outbox."""
        if not self.rate_hz:
            return
        n = len(true_values[CHANNEL_NAMES[0]])
        taken = np.arange(self._skip, n, self._decimation)
        self._skip = (self._skip - n) % self._decimation
        sampled = {name: true_values[name][taken] for name in CHANNEL_NAMES}
        if self.truth_sink is not None:
            self.truth_sink(self.samples_streamed, sampled)
        if not self._pending.size:
            self._pending_first = self.samples_streamed
        self._pending = np.concatenate([self._pending, self.measurement.counts(sampled)])
        self.samples_streamed += len(taken)
        whole = len(self._pending) - len(self._pending) % self.codec.sensor.samples_per_frame
        self._send(self._pending[:whole], self._pending_first)
        self._pending_first += whole
        self._pending = self._pending[whole:]

    def status(self) -> can.Message:
        return self.codec.encode("SENSOR_STATUS", rate_hz=self.rate_hz, samples_streamed=self.samples_streamed,
                                 base_rate_hz=int(self.base_rate_hz), **self.status_tail())

    def _begin(self, rate_hz: int) -> None:
        key = self.next_key if self.next_key is not None else f"recording-{self.recordings}"
        self.next_key = None
        self.recordings += 1
        self.measurement = Measurement(self.realism, key)
        self.on_start()
        self.rate_hz = rate_hz
        self._decimation = int(self.base_rate_hz) // rate_hz
        self._skip = 0
        self.samples_streamed = 0
        self._pending = self._pending[:0]

    def _send(self, counts: np.ndarray, first_sample: int) -> None:
        """Frames for consecutive samples (the last may hold fewer), minus the lost ones."""
        per_frame = self.codec.sensor.samples_per_frame
        n_frames = -(-len(counts) // per_frame)
        if n_frames == 0:
            return
        padded = np.zeros((n_frames * per_frame, counts.shape[1]), dtype=np.int64)
        padded[: len(counts)] = counts
        starts = first_sample + per_frame * np.arange(n_frames)
        sizes = np.minimum(per_frame, first_sample + len(counts) - starts)
        rows = self.codec.sensor.pack(starts, sizes, padded.reshape(n_frames, per_frame, -1))
        for start, size, row, lost in zip(starts, sizes, rows, self.measurement.lost(n_frames)):
            if lost:
                self.lost.append((int(start), int(size)))
            else:
                self.outbox.append(can.Message(arbitration_id=self.codec.sensor.frame_id, data=row.tobytes(),
                                               is_fd=True, bitrate_switch=True, is_extended_id=False))
