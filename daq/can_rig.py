"""The HAL over a python-can bus: the one host-side code path, for the real rig's nodes
and for the simulated ones alike (docs/can-protocol.md).

    with CanRig.open(BusConfig(interface="pcan", channel="PCAN_USBBUS1", f_clock_hz=80_000_000)) as rig:
        rig.clear_faults()
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(10_000)
        rig.actuator.sine(1.0, 0.025)
        for block in rig.sensors.blocks(): ...

Every command is checked against the rig's limits before anything is sent, then waits for
the node's answer (CommandRejected, NodeLost otherwise).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import TypeVar

import can
import numpy as np

from daq.adc import ChannelCalibration
from daq.bus import BusConfig, open_bus
from daq.can_link import NODE_PREFIXES, CanLink
from daq.hal import (
    ActuatorState,
    ActuatorStatus,
    DriveState,
    DriveStatus,
    Fault,
    LoadBankState,
    LoadBankStatus,
    NodeLost,
    RigError,
    RigEvent,
    RigIdentity,
    RigLimits,
    SensorBlock,
)
from daq.stream_decoder import StreamDecoder

CONNECT_TIMEOUT_S = 2.0
PROFILE_POINTS_PER_FRAME = 30
BLOCK_MAX_S = 0.25
"""A block holds at most a quarter second of the stream at any rate (the interlock and
Ctrl-C act between blocks, so they act within that much rig time; a block of a 1 kHz
stream could otherwise hold 10 s),"""
BLOCK_MIN_S = 0.05
"""and, if they come within 0.1 s, at least 50 ms of samples."""
BLOCK_MAX_FRAMES = 3334
"""What the stream's end drains at a time."""
STOP_TIMEOUT_S = 1.0
T = TypeVar("T")


class CanActuator:
    def __init__(self, link: CanLink, limits: RigLimits):
        self._link, self._limits = link, limits

    def sine(self, frequency_hz: float, amplitude_m: float) -> None:
        self._limits.check_sine(frequency_hz, amplitude_m)
        self._link.command("actuator", "ACT_COMMAND", command="SINE", frequency_hz=frequency_hz, amplitude_m=amplitude_m)

    def profile(self, displacement_m: np.ndarray, sample_rate_hz: float) -> None:
        """Upload the profile (ACT_PROFILE_SETUP, ACT_PROFILE_DATA), then start it."""
        displacement_m = np.asarray(displacement_m, dtype=float)
        if sample_rate_hz != round(sample_rate_hz):
            raise ValueError(f"profile sample_rate_hz must be a whole number of hertz, got {sample_rate_hz}")
        self._limits.check_profile(displacement_m, sample_rate_hz)
        self._link.command("actuator", "ACT_PROFILE_SETUP", sample_rate_hz=int(sample_rate_hz), n_points=len(displacement_m))
        padded = np.zeros(math.ceil(len(displacement_m) / PROFILE_POINTS_PER_FRAME) * PROFILE_POINTS_PER_FRAME)
        padded[: len(displacement_m)] = displacement_m
        for first in range(0, len(padded), PROFILE_POINTS_PER_FRAME):
            points = {f"point_{k:02d}_m": float(padded[first + k]) for k in range(PROFILE_POINTS_PER_FRAME)}
            self._link.send("ACT_PROFILE_DATA", first_point=first, **points)
        self._link.command("actuator", "ACT_COMMAND", command="PROFILE_START")

    def hold(self) -> None:
        self._link.command("actuator", "ACT_COMMAND", command="HOLD")

    def stop(self) -> None:
        self._link.command("actuator", "ACT_COMMAND", command="STOP")

    def status(self) -> ActuatorStatus:
        status, heartbeat = _latest(self._link, "actuator")
        return ActuatorStatus(status["position_m"], status["velocity_m_s"], status["force_n"],
                              ActuatorState[str(heartbeat["state"])], Fault(int(heartbeat["faults"])))


class CanLoadBank:
    def __init__(self, link: CanLink, limits: RigLimits):
        self._link, self._limits = link, limits

    def set_resistance_ohm(self, resistance_ohm: float) -> None:
        self._link.command("load_bank", "LB_COMMAND", command="SET_RESISTANCE", resistance_ohm=resistance_ohm)

    def open_circuit(self) -> None:
        self._link.command("load_bank", "LB_COMMAND", command="OPEN_CIRCUIT")

    def status(self) -> LoadBankStatus:
        status, heartbeat = _latest(self._link, "load_bank")
        state = LoadBankState[str(heartbeat["state"])]
        resistance = status["resistance_ohm"] if state is LoadBankState.LOADED else None
        return LoadBankStatus(status["voltage_v"], status["current_a"], resistance, state, Fault(int(heartbeat["faults"])))


class CanDrive:
    def __init__(self, link: CanLink, limits: RigLimits):
        self._link, self._limits = link, limits

    def set_speed_rad_s(self, speed_rad_s: float) -> None:
        self._limits.check_drive_speed(speed_rad_s)
        self._link.command("drive", "DRIVE_COMMAND", command="SET_SPEED", speed_rad_s=speed_rad_s)

    def release(self) -> None:
        self._link.command("drive", "DRIVE_COMMAND", command="RELEASE")

    def status(self) -> DriveStatus:
        status, heartbeat = _latest(self._link, "drive")
        return DriveStatus(status["speed_rad_s"], status["torque_nm"], DriveState[str(heartbeat["state"])],
                           Fault(int(heartbeat["faults"])))


class CanSensorStream:
    def __init__(self, link: CanLink, calibration: Mapping[str, ChannelCalibration] | None):
        self._link = link
        self._calibration = calibration
        self._decoder: StreamDecoder | None = None
        self._min_frames = 1
        self._max_frames = BLOCK_MAX_FRAMES

    @property
    def streaming(self) -> bool:
        return self._decoder is not None

    def start(self, rate_hz: float) -> None:
        if self.streaming:
            raise RigError("the sensor stream is already running; stop it first")
        if rate_hz != round(rate_hz):
            raise ValueError(f"rate_hz must be a whole number of hertz, got {rate_hz}")
        self._link.discard_sensor_frames()
        self._link.accept_sensor_frames = True
        try:
            self._link.command("sensor", "SENSOR_COMMAND", command="START", rate_hz=int(rate_hz))
        except RigError:
            self._link.accept_sensor_frames = False
            raise
        self._decoder = StreamDecoder(self._link.codec.sensor, float(rate_hz), self._calibration)
        per_frame = self._link.codec.sensor.samples_per_frame
        self._min_frames = max(1, int(rate_hz * BLOCK_MIN_S) // per_frame)
        self._max_frames = max(self._min_frames, math.ceil(rate_hz * BLOCK_MAX_S / per_frame))

    def stop(self) -> None:
        """Stop acquisition; samples lost after the last one received become a gap event."""
        decoder, self._decoder = self._decoder, None
        try:
            self._link.command("sensor", "SENSOR_COMMAND", command="STOP")
            if decoder is not None:
                self._report_loss_at_end(decoder)
        finally:
            self._link.accept_sensor_frames = False
            self._link.discard_sensor_frames()

    def blocks(self, timeout_s: float = 2.0) -> Iterator[SensorBlock]:
        while self._decoder is not None:
            decoder = self._decoder
            payloads = self._link.take_sensor_frames(self._min_frames, self._max_frames, timeout_s)
            if not payloads:
                raise NodeLost(f"sensor: no SENSOR_DATA for {timeout_s:g} s while streaming")
            blocks, reports = decoder.decode(payloads)
            for report in reports:
                self._link.log(report.kind, "sensor", report.message, report.data)
            yield from blocks

    def _report_loss_at_end(self, decoder: StreamDecoder) -> None:
        self._link.wait_until(lambda: self._link.latest_number("SENSOR_STATUS", "rate_hz") == 0, STOP_TIMEOUT_S)
        for payloads in iter(lambda: self._link.take_sensor_frames(0, BLOCK_MAX_FRAMES, 0.0), []):
            for report in decoder.decode(payloads)[1]:
                self._link.log(report.kind, "sensor", report.message, report.data)
        streamed = self._link.latest_number("SENSOR_STATUS", "samples_streamed")
        if streamed is None:
            raise NodeLost("sensor: no SENSOR_STATUS after the stream stopped")
        lost = decoder.lost_at_end(int(streamed))
        if lost is not None:
            self._link.log(lost.kind, "sensor", lost.message, lost.data)


class CanRig:
    """A rig over a python-can bus; `open` connects and waits for every node's heartbeat."""

    def __init__(self, link: CanLink, identity: RigIdentity, limits: RigLimits = RigLimits(),
                 calibration: Mapping[str, ChannelCalibration] | None = None):
        self.identity = identity
        self.limits = limits
        self._link = link
        self.actuator = CanActuator(link, limits)
        self.load_bank = CanLoadBank(link, limits)
        self.drive = CanDrive(link, limits)
        self.sensors = CanSensorStream(link, calibration)

    @classmethod
    def open(cls, config: BusConfig, *, name: str = "regen rig", limits: RigLimits = RigLimits(),
             calibration: Mapping[str, ChannelCalibration] | None = None,
             listeners: Sequence[can.Listener] = ()) -> CanRig:
        """`listeners` get every frame read or sent from the first on (a trace: daq/can_trace.py)."""
        bus = open_bus(config)
        link = CanLink(bus, listeners=listeners)
        link.start()
        if not link.wait_until(lambda: all(link.liveness.alive(node) for node in NODE_PREFIXES), CONNECT_TIMEOUT_S):
            missing = [node for node in NODE_PREFIXES if not link.liveness.alive(node)]
            link.close()
            bus.shutdown()
            raise NodeLost(f"no heartbeat within {CONNECT_TIMEOUT_S:g} s from {', '.join(missing)} on {config.describe()}")
        return cls(link, RigIdentity(name, "can", config.describe()), limits, calibration)

    @property
    def time_s(self) -> float:
        return self._link.rig_time_s

    @property
    def frames_received(self) -> int:
        """Frames read from the bus since connecting, of every kind."""
        return self._link.frames_received

    @property
    def frames_sent(self) -> int:
        return self._link.frames_sent

    def between_frames(self, action: Callable[[], T]) -> tuple[T, int, int]:
        """`action()` run between two frames: (its result, frames received, frames sent) then."""
        return self._link.between_frames(action)

    def wait_s(self, duration_s: float) -> None:
        end = self.time_s + duration_s
        if not self._link.wait_until(lambda: self._link.rig_time_s >= end, duration_s + CONNECT_TIMEOUT_S):
            raise NodeLost(f"sensor: the rig clock stopped at {self.time_s:.3f} s")

    def make_safe(self) -> None:
        """Every step is tried even if one fails; the failures are raised together."""
        steps = [self.actuator.hold, self.load_bank.open_circuit, self.drive.release]
        if self.sensors.streaming:
            steps.append(self.sensors.stop)
        failures = []
        for step in steps:
            try:
                step()
            except RigError as exc:
                failures.append(str(exc))
        if failures:
            raise RigError("could not make the rig safe: " + "; ".join(failures))

    def emergency_stop(self, reason: str = "SOFTWARE") -> None:
        self._link.send("HOST_ESTOP", reason=reason)
        self._link.log("estop", "host", f"emergency stop ({reason})")
        if self.sensors.streaming:
            self.sensors.stop()

    def clear_faults(self) -> None:
        for node, prefix in NODE_PREFIXES.items():
            self._link.command(node, f"{prefix}_COMMAND", command="CLEAR_FAULTS")

    def events(self) -> list[RigEvent]:
        return self._link.drain_events()

    def close(self) -> None:
        self._link.close()
        self._link.bus.shutdown()

    def __enter__(self) -> CanRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _latest(link: CanLink, node: str) -> tuple[dict, dict]:
    prefix = NODE_PREFIXES[node]
    status, heartbeat = link.latest(f"{prefix}_STATUS"), link.latest(f"{prefix}_HEARTBEAT")
    if status is None or heartbeat is None or not link.liveness.alive(node):
        raise NodeLost(f"{node}: no status or heartbeat")
    return status, heartbeat
