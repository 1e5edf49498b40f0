"""The host's end of the bus (docs/can-protocol.md): heartbeats out, frames in, commands
answered.

Two threads. `regen-host-rx` reads every frame: sensor frames are queued raw for the
stream; status and heartbeats are decoded and kept, state and fault changes become
events, and each new SENSOR_HEARTBEAT is acknowledged with a HOST_HEARTBEAT at once.
`regen-host-heartbeat` sends HOST_HEARTBEAT every 20 ms regardless, so the nodes keep
hearing the host while nothing else happens.

A consumer that falls behind: from PENDING_FRAMES_ACK queued frames on, the heartbeat's
`ack_time_s` stops advancing (a simulated rig then waits); beyond PENDING_FRAMES_MAX the
frames are dropped and become gaps (a real rig does not wait). Reading never stops, so
commands are answered whatever the consumer does.

Every frame read or sent is stamped with the host's clock (time.time(), never going
back) and goes to the link's listeners (python-can `Listener`s: a raw trace,
daq/can_trace.py), from the thread that has it, and is counted
(`frames_received`, `frames_sent`); `between_frames` runs an action at an instant between
two frames, so counts and trace files agree to the frame. The logger `regen.can` logs
every frame at DEBUG and every event (commands, states, faults, lost nodes) at INFO; it
is silent unless configured (`regen run --log-level debug`).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Mapping, Sequence
from typing import TypeVar

import can

from daq.codec import BadFrame, Codec, SignalValue, numeric
from daq.hal import CommandRejected, CommandResult, Fault, NodeLost, RigEvent
from daq.liveness import Liveness

LOG = logging.getLogger("regen.can")
T = TypeVar("T")
NODE_PREFIXES = {"actuator": "ACT", "load_bank": "LB", "drive": "DRIVE", "sensor": "SENSOR"}
NODE_OF_HEARTBEAT = {f"{prefix}_HEARTBEAT": node for node, prefix in NODE_PREFIXES.items()}
HEARTBEAT_PERIOD_S = 0.02
COMMAND_TIMEOUT_S = 1.0
PENDING_FRAMES_ACK = 20_000
"""Six seconds of the 10 kHz stream."""
PENDING_FRAMES_MAX = 2 * PENDING_FRAMES_ACK
RECV_POLL_S = 0.05
BATCH_WAIT_S = 0.1


class CanLink:
    def __init__(self, bus: can.BusABC, codec: Codec | None = None, listeners: Sequence[can.Listener] = ()):
        self.bus = bus
        self.codec = codec or Codec()
        self.liveness = Liveness(NODE_PREFIXES)
        self.rig_time_s = 0.0
        """The sensor node's clock, from its latest heartbeat."""
        self.acked_s = 0.0
        """The rig time acknowledged to the nodes: all sensor frames before it are queued."""
        self.dropped_frames = 0
        self.frames_received = 0
        """Frames read from the bus, error frames excepted."""
        self.frames_sent = 0
        self._listeners = tuple(listeners)
        self._tap_lock = threading.Lock()
        self._last_stamp_s = 0.0
        self.accept_sensor_frames = False
        self._latest: dict[str, dict] = {}
        self._arrival: dict[str, int] = defaultdict(lambda: -1)
        """Per message, the index (among frames kept) of its latest arrival."""
        self._answer: dict[str, tuple[int, int]] = {}
        """Per status message, (last_counter, arrival index of the first status with it)."""
        self._kept = 0
        self._sensor_frames: deque[bytes] = deque()
        self._events: deque[RigEvent] = deque()
        self._cond = threading.Condition()
        self._send_lock = threading.RLock()
        self._heartbeat_counter = 0
        self._heartbeat_sent_s = 0.0
        self._command_counter = 0
        self._stopping = threading.Event()
        self._threads = [threading.Thread(target=self._receive_loop, name="regen-host-rx", daemon=True),
                         threading.Thread(target=self._heartbeat_loop, name="regen-host-heartbeat", daemon=True)]

    def start(self) -> None:
        for thread in self._threads:
            thread.start()

    def close(self) -> None:
        """Stop both threads; the host heartbeat stops with them (the bus stays open)."""
        self._stopping.set()
        with self._cond:
            self._cond.notify_all()
        for thread in self._threads:
            thread.join()

    def send(self, name: str, **signals: SignalValue) -> None:
        frame = self.codec.encode(name, **signals)
        frame.is_rx = False
        with self._send_lock:
            self.bus.send(frame)
            self._tapped(frame, sent=True)
            LOG.debug("sent %s", frame)

    def between_frames(self, action: Callable[[], T]) -> tuple[T, int, int]:
        """`action()` run between two frames: (its result, frames received, frames sent) then."""
        with self._tap_lock:
            return action(), self.frames_received, self.frames_sent

    def latest(self, name: str) -> dict[str, SignalValue] | None:
        """The signals of the last frame received of that message."""
        with self._cond:
            return self._latest.get(name)

    def latest_number(self, name: str, signal: str) -> float | None:
        """One numeric signal of the last frame received of that message (None before one came)."""
        frame = self.latest(name)
        return None if frame is None else numeric(frame).get(signal)

    def command(self, node: str, message: str, **signals: SignalValue) -> None:
        """Send a command and wait for the node's answer; raises unless ACCEPTED.

        Returns once a heartbeat sent after the answer has arrived too, so the node's
        state as the host knows it already reflects the command.
        """
        if not self.liveness.alive(node):
            raise NodeLost(f"{node}: no heartbeat, cannot send {message}")
        status, heartbeat = f"{NODE_PREFIXES[node]}_STATUS", f"{NODE_PREFIXES[node]}_HEARTBEAT"
        with self._cond:
            counter, sent_at = self._next_counter(status), self._kept
        self.send(message, counter=counter, **signals)
        self.log("command", node, f"{message} {_describe(signals)}")
        answered = self.wait_until(lambda: self._answered_at(status, counter) >= sent_at, COMMAND_TIMEOUT_S)
        answered_at = self._answered_at(status, counter)
        if not answered or not self.wait_until(lambda: self._arrival[heartbeat] > answered_at, COMMAND_TIMEOUT_S):
            raise NodeLost(f"{node} did not answer {message} within {COMMAND_TIMEOUT_S:g} s")
        result = CommandResult[str(self._latest[status]["last_result"])]
        if result is not CommandResult.ACCEPTED:
            raise CommandRejected(f"{node} refused {message} {_describe(signals)}: {result.name}")

    def wait_until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (wall time) until condition() holds, checked whenever a frame is kept."""
        with self._cond:
            return self._cond.wait_for(condition, timeout_s)

    def take_sensor_frames(self, min_frames: int, max_frames: int, timeout_s: float) -> list[bytes]:
        """Up to max_frames queued SENSOR_DATA payloads: waits up to BATCH_WAIT_S for
        min_frames, then up to timeout_s for any."""
        with self._cond:
            stopping = self._stopping.is_set
            if not self._cond.wait_for(lambda: len(self._sensor_frames) >= min_frames or stopping(), BATCH_WAIT_S):
                self._cond.wait_for(lambda: self._sensor_frames or stopping(), timeout_s)
            taken = [self._sensor_frames.popleft() for _ in range(min(max_frames, len(self._sensor_frames)))]
            catch_up = self.acked_s < self.rig_time_s and len(self._sensor_frames) < PENDING_FRAMES_ACK
        if catch_up:
            self._send_heartbeat()
        return taken

    def discard_sensor_frames(self) -> None:
        with self._cond:
            self._sensor_frames.clear()
        self._send_heartbeat()

    def log(self, kind: str, source: str, message: str, data: Mapping[str, float | int | str] | None = None) -> None:
        LOG.info("%s (%s): %s", kind, source, message)
        self._events.append(RigEvent(self.rig_time_s, kind, source, message, dict(data or {})))

    def drain_events(self) -> list[RigEvent]:
        return [self._events.popleft() for _ in range(len(self._events))]

    def _receive_loop(self) -> None:
        while not self._stopping.is_set():
            try:
                frame = self.bus.recv(timeout=RECV_POLL_S)
            except can.CanError as exc:
                self.log("bus_error", "host", str(exc))
                time.sleep(RECV_POLL_S)
                continue
            if frame is None and len(self._sensor_frames) >= PENDING_FRAMES_ACK:
                self.liveness.frame_arrived()  # the host holds the rig back: silence is expected
            elif frame is None:
                self._check_liveness()
            else:
                self._tapped(frame, sent=False)
                LOG.debug("received %s", frame)
                if not frame.is_error_frame:
                    self._handle(frame)

    def _tapped(self, frame: can.Message, sent: bool) -> None:
        """Stamp the frame with the host's clock, count it and hand it to the listeners,
        between_frames waiting meanwhile. One clock for both directions keeps the
        timestamps in the order the host saw the frames, which every trace format needs
        (an interface's own receive timestamps may run on another clock)."""
        with self._tap_lock:
            self._last_stamp_s = frame.timestamp = max(time.time(), self._last_stamp_s)
            if sent:
                self.frames_sent += 1
            elif not frame.is_error_frame:
                self.frames_received += 1
            for listener in self._listeners:
                listener.on_message_received(frame)

    def _handle(self, frame: can.Message) -> None:
        self.liveness.frame_arrived()
        if frame.arbitration_id == self.codec.sensor.frame_id and not frame.is_extended_id:
            if self.accept_sensor_frames:
                self._queue_sensor_frame(bytes(frame.data))
            return
        try:
            decoded = self.codec.decode(frame)
        except BadFrame as exc:
            self.log(exc.kind, "host", str(exc), {"frame_id": frame.arbitration_id})
            return
        node = NODE_OF_HEARTBEAT.get(decoded.name)
        if node is not None:
            self._heartbeat(node, decoded.signals)
        with self._cond:
            self._latest[decoded.name] = decoded.signals
            self._arrival[decoded.name] = self._kept
            if "last_counter" in decoded.signals:
                self._note_answer(decoded.name, int(numeric(decoded.signals)["last_counter"]))
            self._kept += 1
            self._cond.notify_all()

    def _next_counter(self, status: str) -> int:
        """The next command counter, never the one the node last answered."""
        self._command_counter = (self._command_counter + 1) % 256
        if self._answer.get(status, (None,))[0] == self._command_counter:
            self._command_counter = (self._command_counter + 1) % 256
        return self._command_counter

    def _answered_at(self, status: str, counter: int) -> int:
        """Arrival index of the status answering `counter`, -1 if none has come."""
        stored_counter, arrival = self._answer.get(status, (None, -1))
        return arrival if stored_counter == counter else -1

    def _note_answer(self, status: str, counter: int) -> None:
        if self._answer.get(status, (None,))[0] != counter:
            self._answer[status] = (counter, self._kept)

    def _queue_sensor_frame(self, payload: bytes) -> None:
        with self._cond:
            if len(self._sensor_frames) < PENDING_FRAMES_MAX:
                self._sensor_frames.append(payload)
                self._cond.notify_all()
                return
        if self.dropped_frames == 0:
            self.log("host_overrun", "host", f"more than {PENDING_FRAMES_MAX} sensor frames unread: dropping them")
        self.dropped_frames += 1

    def _heartbeat(self, node: str, signals: dict) -> None:
        previous = self._latest.get(f"{NODE_PREFIXES[node]}_HEARTBEAT")
        self.liveness.heard(node, float(signals["node_time_s"]))
        if node == "sensor":
            self.rig_time_s = float(signals["node_time_s"])
            self._send_heartbeat()
        if previous is None or str(previous["state"]) != str(signals["state"]):
            self.log("state", node, f"{node}: {signals['state']}", {"state": str(signals["state"])})
        was = Fault(int(previous["faults"])) if previous is not None else Fault.NONE
        faults = Fault(int(signals["faults"]))
        if faults != was:
            self.log("fault", node, f"{node} faults: {faults.name or 'cleared'}", {"faults": int(faults)})
        self._check_liveness()

    def _check_liveness(self) -> None:
        for node in self.liveness.newly_lost():
            self.log("node_lost", node, f"{node}: heartbeat lost")

    def _heartbeat_loop(self) -> None:
        while not self._stopping.wait(HEARTBEAT_PERIOD_S / 2):
            if time.monotonic() - self._heartbeat_sent_s >= HEARTBEAT_PERIOD_S:
                self._send_heartbeat()

    def _send_heartbeat(self) -> None:
        """HOST_HEARTBEAT, acknowledging the rig time unless the consumer is far behind."""
        with self._send_lock:
            if len(self._sensor_frames) < PENDING_FRAMES_ACK:
                self.acked_s = self.rig_time_s
            self._heartbeat_counter = (self._heartbeat_counter + 1) % 256
            try:
                self.send("HOST_HEARTBEAT", counter=self._heartbeat_counter, ack_time_s=self.acked_s)
            except can.CanError as exc:
                self.log("bus_error", "host", f"HOST_HEARTBEAT: {exc}")
            self._heartbeat_sent_s = time.monotonic()


def _describe(signals: Mapping[str, object]) -> str:
    return " ".join(f"{name}={value}" for name, value in signals.items())
