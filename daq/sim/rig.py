"""The simulated rig: actuator, load bank, drive and sensor node on one CAN connection,
stepping model.Simulator in simulated time (docs/can-protocol.md, "Simulated rig").

One thread advances the rig in 10 ms blocks: it reads the host's frames, moves the
actuator, applies load and drive, advances the model, and sends sensor frames, status
(every block) and heartbeats (every other block), in that order.

Pacing. With `realtime=True`, or while no host is heard, blocks follow the wall clock.
Otherwise the rig runs as fast as the host keeps up: it never gets more than 40 ms of
rig time ahead of the latest HOST_HEARTBEAT.ack_time_s. The host-heartbeat timeout
(100 ms) counts rig time. While the rig waits for the host, rig time stands still and
nothing moves; a host silent for 1 s of wall time then is declared lost all the same.

Reproducible to the sample. Each sensor START begins a recording from the model at rest
in the configuration commanded so far (accumulator, load, drive set-point), the motion
commanded so far replayed from its first sample, the measurement's noise seeded by
(seed, recording key), at a block boundary; from there on everything is rig time. So a
recording depends on the commands and their order, never on when they arrived or how
fast the host is: pacing (above, and `realtime`) changes when frames are delivered, not
what they hold. The executor commands a run's set-up and motion before its START and
names the recording after the run (`name_next_recording`); a run's rest window is a
recording of its own before the motion is commanded (the actuator settled: the model at
rest, held still), named `<run id>:rest`.

The rig is its own parameter set (`parameters`, default the packaged one) with
`hidden_overrides` on top, the sealed truth (daq/sim/variants.py draws random ones); it
is integrated at `rtol` (default RIG_RTOL, below the measurement noise). Nothing the rig
sends over the bus reveals either.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping

import can
import numpy as np

from daq.bus import BusConfig, open_bus
from daq.channels import CHANNEL_NAMES
from daq.codec import BadFrame, Codec, SignalValue, numeric
from daq.hal import Fault, RigLimits
from daq.sim.actuator import ActuatorNode
from daq.sim.drive import DriveNode
from daq.sim.load_bank import LoadBankNode
from daq.sim.node import Node
from daq.sim.realism import Realism
from daq.sim.sensor_node import SensorNode, TruthSink
from model import ParameterSet, Simulator, load_parameters

RIG_RTOL = 1e-6
"""The rig's integration tolerance: its own numerical error stays below the measurement
noise (the model's default 1e-4 leaves 0.5-1 % pressure error; docs/model.md)."""

BLOCK_S = 0.01
HEARTBEAT_EVERY_BLOCKS = 2
HOST_TIMEOUT_S = 0.1
"""Rig time without a host heartbeat before the nodes go safe."""
FROZEN_HOST_TIMEOUT_S = 1.0
"""Wall time without a host heartbeat while the rig waits for the host (rig time frozen)."""
LEAD_S = 0.04
WAIT_POLL_S = 0.005


class SimulatedRig:
    """Start it (or use it as a context manager) before the host connects."""

    def __init__(self, bus_config: BusConfig = BusConfig(), *, accumulator_l: float = 0.32,
                 parameters: ParameterSet | None = None, hidden_overrides: Mapping[str, float] | None = None,
                 sample_rate_hz: float = 10_000.0, realism: Realism = Realism(), realtime: bool = False,
                 limits: RigLimits = RigLimits(), truth_sink: TruthSink | None = None, rtol: float = RIG_RTOL):
        base = parameters if parameters is not None else load_parameters()
        self._parameters = base.with_values(hidden_overrides or {}, origin="hidden extension")
        self.bus_config = bus_config
        self.sample_rate_hz = sample_rate_hz
        self.realtime = realtime
        self.rtol = rtol
        self.codec = Codec()
        self.actuator = ActuatorNode(self.codec, sample_rate_hz, limits)
        self.load_bank = LoadBankNode(self.codec, limits)
        self.drive = DriveNode(self.codec)
        self.sensor = SensorNode(self.codec, sample_rate_hz, realism, truth_sink, on_start=self._begin_recording)
        self.nodes: tuple[Node, ...] = (self.actuator, self.load_bank, self.drive, self.sensor)
        self.log: list[tuple[float, str]] = []
        """(rig time, what happened) for host loss, emergency stops and ignored frames."""
        self.host_losses: list[tuple[float, float]] = []
        """(rig time the host was last heard, rig time it was declared lost)."""
        self.error: Exception | None = None
        self._simulator = self._at_rest(accumulator_l)
        self._block_samples = round(BLOCK_S * sample_rate_hz)
        self._samples = 0
        self._blocks = 0
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._bus: can.BusABC | None = None
        self._host = _HostWatch()
        self._pace = _Pace()
        self._handlers: dict[str, Callable[[Mapping[str, SignalValue]], None]] = {
            "HOST_HEARTBEAT": self._host_heartbeat,
            "HOST_ESTOP": self._emergency_stop,
            "ACT_COMMAND": self.actuator.command,
            "ACT_PROFILE_SETUP": self.actuator.profile_setup,
            "ACT_PROFILE_DATA": self.actuator.profile_data,
            "LB_COMMAND": self.load_bank.command,
            "DRIVE_COMMAND": self.drive.command,
            "SENSOR_COMMAND": self.sensor.command,
        }

    @property
    def time_s(self) -> float:
        return self._samples / self.sample_rate_hz

    @property
    def accumulator_l(self) -> float:
        return self._simulator.accumulator_l

    @property
    def _live_bus(self) -> can.BusABC:
        """The bus the nodes talk on, from start() on."""
        if self._bus is None:
            raise RuntimeError("the simulated rig is not started: call start() first")
        return self._bus

    def start(self) -> SimulatedRig:
        self._simulator.warm_up()  # compile before the nodes go live: heartbeats must not wait on it
        self._bus = open_bus(self.bus_config)
        self._thread = threading.Thread(target=self._run, name="regen-sim", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join()
        if self._bus is not None:
            self._bus.shutdown()

    def __enter__(self) -> SimulatedRig:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def change_accumulator(self, accumulator_l: float) -> None:
        """The operator's manual step: a new accumulator, fitted with the piston at rest."""
        with self._lock:
            if not self.actuator.trajectory.settled:
                raise RuntimeError("change the accumulator only with the actuator at rest (hold or stop it first)")
            self._simulator = self._at_rest(accumulator_l)

    def name_next_recording(self, key: str) -> None:
        """The key (a run id) that seeds the next recording's measurement noise."""
        self.sensor.next_key = key

    def _at_rest(self, accumulator_l: float) -> Simulator:
        """The model at rest with this accumulator, the piston where the actuator is, the
        load and drive as commanded."""
        trajectory = self.actuator.trajectory
        simulator = Simulator(self._parameters, accumulator_l, self.sample_rate_hz, rtol=self.rtol,
                              initial_displacement_m=trajectory.position_m, initial_velocity_m_s=trajectory.velocity_m_s)
        simulator.set_load_ohm(self.load_bank.load_ohm)
        simulator.set_drive_speed_rad_s(self.drive.speed_rad_s)
        return simulator

    def _begin_recording(self) -> None:
        """A sensor START (module docstring, "Reproducible to the sample")."""
        with self._lock:
            self.actuator.trajectory.restart()
            self.drive.restart()
            self._simulator = self._at_rest(self._simulator.accumulator_l)

    def _run(self) -> None:
        """The rig's thread; should it fail, the nodes fall silent and `error` says why."""
        try:
            self._loop()
        except Exception as exc:
            self.error = exc
            self.log.append((self.time_s, f"simulated rig stopped: {exc!r}"))
            raise

    def _loop(self) -> None:
        while not self._stopping.is_set():
            self._receive(timeout_s=0.0)
            if self._waiting_for_host():
                self._receive(timeout_s=WAIT_POLL_S)
                if self._host.silent_for_wall(FROZEN_HOST_TIMEOUT_S):
                    self._host_lost()
                continue
            with self._lock:
                self._step()
            self._pace.keep(self.time_s, paced=self.realtime or not self._host.present)

    def _waiting_for_host(self) -> bool:
        return not self.realtime and self._host.present and self.time_s - self._host.ack_s > LEAD_S

    def _receive(self, timeout_s: float) -> None:
        """Handle the host's frames; answer commands at once (after the last samples a
        STOP produced)."""
        frame = self._live_bus.recv(timeout=timeout_s)
        while frame is not None:
            self._handle(frame)
            frame = self._live_bus.recv(timeout=0.0)
        self._send_outbox()
        for node in self.nodes:
            for answer in node.answer_frames(self.time_s):
                self._live_bus.send(answer)

    def _send_outbox(self) -> None:
        frames, self.sensor.outbox = self.sensor.outbox, []
        for frame in frames:
            self._live_bus.send(frame)

    def _handle(self, frame: can.Message) -> None:
        try:
            decoded = self.codec.decode(frame)
            handler = self._handlers[decoded.name]
        except (BadFrame, KeyError) as exc:
            self.log.append((self.time_s, f"ignored frame 0x{frame.arbitration_id:X}: {exc}"))
            return
        handler(decoded.signals)

    def _host_heartbeat(self, signals: Mapping[str, SignalValue]) -> None:
        self._host.heard(self.time_s, numeric(signals)["ack_time_s"])

    def _emergency_stop(self, signals: Mapping[str, SignalValue]) -> None:
        self.log.append((self.time_s, f"emergency stop ({signals['reason']})"))
        for node in self.nodes:
            node.trip(Fault.EMERGENCY_STOP)

    def _host_lost(self) -> None:
        self._host.present = False
        self.host_losses.append((self._host.heard_s, self.time_s))
        self.log.append((self.time_s, f"host heartbeat lost (last heard at {self._host.heard_s:.3f} s)"))
        for node in self.nodes:
            node.trip(Fault.HOST_HEARTBEAT_LOST)

    def _step(self) -> None:
        if self._host.present and self.time_s - self._host.heard_s > HOST_TIMEOUT_S:
            self._host_lost()
        x, v, a = self.actuator.trajectory.next(self._block_samples)
        self._apply_load_and_drive()
        channels = _transducer_values(self._simulator.advance(x, v, a).channels)
        self._samples += self._block_samples
        self._blocks += 1
        self._observe(channels)
        self.sensor.publish(channels)
        self._send_outbox()
        frames = [node.status() for node in self.nodes]
        if self._blocks % HEARTBEAT_EVERY_BLOCKS == 0:
            frames += [node.heartbeat(self.time_s) for node in self.nodes]
        for frame in frames:
            self._live_bus.send(frame)

    def _apply_load_and_drive(self) -> None:
        if self.load_bank.load_ohm != self._simulator.load_ohm:
            self._simulator.set_load_ohm(self.load_bank.load_ohm)
        speed = self.drive.ramp(BLOCK_S)
        if speed != self._simulator.drive_speed_rad_s:
            self._simulator.set_drive_speed_rad_s(speed)

    def _observe(self, channels: Mapping[str, np.ndarray]) -> None:
        self.actuator.observe(float(channels["force_n"][-1]))
        current = channels["current_a"]
        self.load_bank.observe(float(channels["voltage_v"][-1]), float(np.max(np.abs(current))), float(current[-1]))
        self.drive.observe(float(channels["speed_rad_s"][-1]), float(channels["torque_nm"][-1]))


def _transducer_values(channels: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """What the rig's transducers see. A channel the model leaves undefined (NaN: the
    hydraulics in the offline generator set-up) reads 0, as an idle transducer does."""
    return {name: np.nan_to_num(channels[name], nan=0.0) for name in CHANNEL_NAMES}


class _HostWatch:
    """When the host was last heard, in rig and wall time, and what it acknowledged."""

    def __init__(self) -> None:
        self.present = False
        self.heard_s = 0.0
        self.heard_wall_s = 0.0
        self.ack_s = 0.0

    def heard(self, rig_time_s: float, ack_s: float) -> None:
        self.present = True
        self.heard_s, self.heard_wall_s, self.ack_s = rig_time_s, time.monotonic(), ack_s

    def silent_for_wall(self, timeout_s: float) -> bool:
        return time.monotonic() - self.heard_wall_s > timeout_s


class _Pace:
    """Holds rig time to the wall clock while pacing; re-anchors when pacing resumes."""

    def __init__(self) -> None:
        self._anchor: tuple[float, float] | None = None

    def keep(self, rig_time_s: float, paced: bool) -> None:
        if not paced:
            self._anchor = None
            return
        if self._anchor is None:
            self._anchor = (time.monotonic(), rig_time_s)
        wall0, rig0 = self._anchor
        delay = wall0 + (rig_time_s - rig0) - time.monotonic()
        if delay > 0:
            time.sleep(delay)
