"""The host's end of the bus (docs/can-protocol.md): heartbeats out, frames in, commands
answered.

Two threads. `regen-host-rx` reads every frame: sensor frames are queued raw for the
stream (at most MAX_PENDING_FRAMES; beyond that it stops reading, so a simulated rig
waits and a real bus's receive buffer overflows into gaps that the sequence numbers
show); status and heartbeats are decoded and kept, state and fault changes become
events, and each new SENSOR_HEARTBEAT is acknowledged with a HOST_HEARTBEAT at once.
`regen-host-heartbeat` sends HOST_HEARTBEAT every 20 ms regardless, so the nodes keep
hearing the host while nothing else happens.
"""

from __future__ import annotations

import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Mapping

import can

from daq.codec import SENSOR_DATA, BadFrame, Codec
from daq.hal import CommandRejected, CommandResult, Fault, NodeLost, RigEvent
from daq.liveness import Liveness

NODE_PREFIXES = {"actuator": "ACT", "load_bank": "LB", "drive": "DRIVE", "sensor": "SENSOR"}
NODE_OF_HEARTBEAT = {f"{prefix}_HEARTBEAT": node for node, prefix in NODE_PREFIXES.items()}
HEARTBEAT_PERIOD_S = 0.02
COMMAND_TIMEOUT_S = 1.0
MAX_PENDING_FRAMES = 20_000
"""Six seconds of the sensor stream."""
RECV_POLL_S = 0.05


class CanLink:
    def __init__(self, bus: can.BusABC, codec: Codec | None = None):
        self.bus = bus
        self.codec = codec or Codec()
        self.liveness = Liveness(NODE_PREFIXES)
        self.rig_time_s = 0.0
        """The sensor node's clock, from its latest heartbeat."""
        self.accept_sensor_frames = False
        self._latest: dict[str, dict] = {}
        self._received: dict[str, int] = defaultdict(int)
        self._sensor_frames: deque[bytes] = deque()
        self._events: deque[RigEvent] = deque()
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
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

    def send(self, name: str, **signals: object) -> None:
        frame = self.codec.encode(name, **signals)
        with self._send_lock:
            self.bus.send(frame)

    def latest(self, name: str) -> dict | None:
        """The signals of the last frame received of that message."""
        with self._cond:
            return self._latest.get(name)

    def command(self, node: str, message: str, **signals: object) -> None:
        """Send a command and wait for the node's answer; raises unless ACCEPTED."""
        if not self.liveness.alive(node):
            raise NodeLost(f"{node}: no heartbeat, cannot send {message}")
        status = f"{NODE_PREFIXES[node]}_STATUS"
        with self._cond:
            self._command_counter = (self._command_counter + 1) % 256
            counter, seen = self._command_counter, self._received[status]
        self.send(message, counter=counter, **signals)
        self.log("command", node, f"{message} {_describe(signals)}")
        answered = self.wait_until(lambda: self._received[status] > seen and self._latest[status]["last_counter"] == counter,
                                   COMMAND_TIMEOUT_S)
        if not answered:
            raise NodeLost(f"{node} did not answer {message} within {COMMAND_TIMEOUT_S:g} s")
        result = CommandResult[str(self._latest[status]["last_result"])]
        if result is not CommandResult.ACCEPTED:
            raise CommandRejected(f"{node} refused {message} {_describe(signals)}: {result.name}")

    def wait_until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (wall time) until condition() holds, checked whenever a frame is kept."""
        with self._cond:
            return self._cond.wait_for(condition, timeout_s)

    def take_sensor_frames(self, max_frames: int, timeout_s: float) -> list[bytes]:
        """Up to max_frames queued SENSOR_DATA payloads, waiting up to timeout_s for one."""
        with self._cond:
            self._cond.wait_for(lambda: self._sensor_frames or self._stopping.is_set(), timeout_s)
            taken = [self._sensor_frames.popleft() for _ in range(min(max_frames, len(self._sensor_frames)))]
            self._cond.notify_all()
        return taken

    def discard_sensor_frames(self) -> None:
        with self._cond:
            self._sensor_frames.clear()
            self._cond.notify_all()

    def log(self, kind: str, source: str, message: str, data: Mapping[str, object] | None = None) -> None:
        self._events.append(RigEvent(self.rig_time_s, kind, source, message, dict(data or {})))

    def drain_events(self) -> list[RigEvent]:
        return [self._events.popleft() for _ in range(len(self._events))]

    def _receive_loop(self) -> None:
        while not self._stopping.is_set():
            if len(self._sensor_frames) >= MAX_PENDING_FRAMES:
                with self._cond:
                    self._cond.wait(RECV_POLL_S)
                continue
            try:
                frame = self.bus.recv(timeout=RECV_POLL_S)
            except can.CanError as exc:
                self.log("bus_error", "host", str(exc))
                time.sleep(RECV_POLL_S)
                continue
            if frame is None:
                self._check_liveness()
            elif not frame.is_error_frame:
                self._handle(frame)

    def _handle(self, frame: can.Message) -> None:
        self.liveness.frame_arrived()
        if frame.arbitration_id == self.codec.sensor.frame_id and not frame.is_extended_id:
            if self.accept_sensor_frames:
                with self._cond:
                    self._sensor_frames.append(bytes(frame.data))
                    self._cond.notify_all()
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
            self._received[decoded.name] += 1
            self._cond.notify_all()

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
        self._heartbeat_counter = (self._heartbeat_counter + 1) % 256
        try:
            self.send("HOST_HEARTBEAT", counter=self._heartbeat_counter, ack_time_s=self.rig_time_s)
        except can.CanError as exc:
            self.log("bus_error", "host", f"HOST_HEARTBEAT: {exc}")
        self._heartbeat_sent_s = time.monotonic()


def _describe(signals: Mapping[str, object]) -> str:
    return " ".join(f"{name}={value}" for name, value in signals.items())
