"""The rig's hardware-abstraction layer: what the code above the bus may ask of a rig.

Two backends implement these protocols with the same code path: `daq.can_rig.CanRig` over
a python-can bus, which talks either to the real rig's nodes or to the simulated ones in
`daq.sim` (docs/can-protocol.md). The code above cannot tell which it has.

The enumerations below are the protocol's value tables (`daq/regen.dbc`, VAL_ entries);
a test holds the two equal. All quantities are SI; the unit is in every name.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Protocol, TypeVar

import numpy as np

from daq.adc import ChannelCalibration

T = TypeVar("T")


class ActuatorState(enum.IntEnum):
    """ACT_HEARTBEAT.state (docs/can-protocol.md, "Actuator")."""

    IDLE = 0
    SINE = 1
    PROFILE = 2
    HOLDING = 3
    STOPPING = 4


class LoadBankState(enum.IntEnum):
    """LB_HEARTBEAT.state."""

    OPEN_CIRCUIT = 0
    LOADED = 1


class DriveState(enum.IntEnum):
    """DRIVE_HEARTBEAT.state: RELEASED leaves the shaft free (the regenerative set-up)."""

    RELEASED = 0
    SPEED_CONTROL = 1


class SensorState(enum.IntEnum):
    """SENSOR_HEARTBEAT.state."""

    IDLE = 0
    STREAMING = 1


class Fault(enum.IntFlag):
    """The `faults` bit field of every node heartbeat; latched until CLEAR_FAULTS."""

    NONE = 0
    HOST_HEARTBEAT_LOST = 1
    EMERGENCY_STOP = 2
    OVER_CURRENT = 4


class CommandResult(enum.IntEnum):
    """`last_result` of every status message: the node's answer to the last command."""

    NONE = 0
    ACCEPTED = 1
    REJECTED_STATE = 2
    REJECTED_RANGE = 3
    REJECTED_PROFILE = 4
    REJECTED_FAULT = 5
    UNKNOWN_COMMAND = 6


class RigError(RuntimeError):
    """The rig cannot do what was asked; the message says what and why."""


class CommandRejected(RigError):
    """A node answered a command with a rejection (CommandResult other than ACCEPTED)."""


class LimitError(RigError):
    """A command would take the rig beyond one of its limits; nothing was sent."""


class NodeLost(RigError):
    """A node's heartbeat stopped (docs/can-protocol.md, "Heartbeats and timeouts")."""


@dataclass(frozen=True)
class ActuatorStatus:
    position_m: float
    velocity_m_s: float
    force_n: float
    state: ActuatorState
    faults: Fault


@dataclass(frozen=True)
class LoadBankStatus:
    voltage_v: float
    current_a: float
    resistance_ohm: float | None
    """None while the load bank is open circuit."""
    state: LoadBankState
    faults: Fault


@dataclass(frozen=True)
class DriveStatus:
    speed_rad_s: float
    torque_nm: float
    state: DriveState
    faults: Fault


@dataclass(frozen=True)
class SensorBlock:
    """Contiguous samples of every channel, calibrated, in physical units.

    Samples are numbered from 0 at the stream's start. `missing_before` samples were lost
    between the previous block and this one (a gap: recorded, never interpolated). A
    sample whose ADC count sat on a rail (the sensor was out of range) is NaN here and
    reported as an `out_of_range` RigEvent.
    """

    first_sample: int
    sample_rate_hz: float
    channels: Mapping[str, np.ndarray]
    calibration: Mapping[str, ChannelCalibration]
    missing_before: int = 0

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.channels.values())))

    @property
    def end_sample(self) -> int:
        return self.first_sample + self.n_samples

    @property
    def start_time_s(self) -> float:
        """Time of the first sample since the stream started."""
        return self.first_sample / self.sample_rate_hz


@dataclass(frozen=True)
class RigEvent:
    """Something the event log of a run file records: command, state, fault, gap, ..."""

    rig_time_s: float
    kind: str
    """One of: command, state, fault, gap, malformed, out_of_range, node_lost, estop."""
    source: str
    """The node (actuator, load_bank, drive, sensor) or `host`."""
    message: str
    data: Mapping[str, float | int | str] = field(default_factory=dict)


@dataclass(frozen=True)
class RigIdentity:
    name: str
    backend: str
    """`can` for a python-can bus; the bus description says which interface."""
    bus: str


@dataclass(frozen=True)
class LimitViolation:
    quantity: str
    value: float
    limit: float
    limit_field: str

    def __str__(self) -> str:
        return f"{self.quantity} {self.value:.4g} exceeds {self.limit_field} = {self.limit:.4g}"


# Which channel each limit watches, by the limit's field name.
_LIVE_LIMITS = (
    ("p_cap_pa", "pressure_max_pa"),
    ("p_rod_pa", "pressure_max_pa"),
    ("p_acc_pa", "pressure_max_pa"),
    ("p_motor_pa", "pressure_max_pa"),
    ("speed_rad_s", "motor_speed_max_rad_s"),
    ("speed_rad_s", "generator_speed_max_rad_s"),
    ("current_a", "current_max_a"),
    ("velocity_m_s", "velocity_max_m_s"),
    ("displacement_m", "displacement_max_m"),
)


SENSOR_RATE_RANGE_HZ = (1, 10_000)
"""The sensor node samples at a whole number of hertz in this range (daq/regen.dbc,
SENSOR_COMMAND.rate_hz)."""


@dataclass(frozen=True)
class RigLimits:
    """What the rig must never see: Table 1 of the paper (same names as campaign limits)."""

    pressure_max_pa: float = 200e5
    motor_speed_max_rad_s: float = 245.0
    generator_speed_max_rad_s: float = 215.0
    current_max_a: float = 10.0
    velocity_max_m_s: float = 1.9
    displacement_max_m: float = 0.100

    def check_sine(self, frequency_hz: float, amplitude_m: float) -> None:
        """Raise LimitError if a sine excitation would exceed stroke or velocity."""
        self._check("sine amplitude_m", abs(amplitude_m), "displacement_max_m")
        self._check("sine peak velocity_m_s", 2 * math.pi * frequency_hz * abs(amplitude_m), "velocity_max_m_s")

    def check_profile(self, displacement_m: np.ndarray, sample_rate_hz: float) -> None:
        """Raise LimitError if a displacement profile would exceed stroke or velocity."""
        self._check("profile displacement_m", float(np.max(np.abs(displacement_m))), "displacement_max_m")
        if len(displacement_m) > 1:
            peak_velocity = float(np.max(np.abs(np.diff(displacement_m)))) * sample_rate_hz
            self._check("profile peak velocity_m_s", peak_velocity, "velocity_max_m_s")

    def check_drive_speed(self, speed_rad_s: float) -> None:
        self._check("drive speed_rad_s", abs(speed_rad_s), "generator_speed_max_rad_s")

    def violations(self, channels: Mapping[str, np.ndarray]) -> list[LimitViolation]:
        """Every live limit the samples break (NaN samples are ignored)."""
        found = []
        for name, limit_field in _LIVE_LIMITS:
            values = channels.get(name)
            if values is None or not np.any(np.isfinite(values)):
                continue
            peak = float(np.nanmax(np.abs(values)))
            limit = getattr(self, limit_field)
            if peak > limit:
                found.append(LimitViolation(name, peak, limit, limit_field))
        return found

    def _check(self, quantity: str, value: float, limit_field: str) -> None:
        limit = getattr(self, limit_field)
        if value > limit:
            raise LimitError(str(LimitViolation(quantity, value, limit, limit_field)))


class Actuator(Protocol):
    """The four-post simulator corner driving the piston rod (+ = compression)."""

    def sine(self, frequency_hz: float, amplitude_m: float) -> None: ...

    def profile(self, displacement_m: np.ndarray, sample_rate_hz: float) -> None: ...

    def hold(self) -> None:
        """Velocity ramps to zero; the piston holds where it stopped."""

    def stop(self) -> None:
        """Velocity ramps to zero, the piston returns to mid-stroke, then idles."""

    def status(self) -> ActuatorStatus: ...


class LoadBank(Protocol):
    def set_resistance_ohm(self, resistance_ohm: float) -> None: ...

    def open_circuit(self) -> None: ...

    def status(self) -> LoadBankStatus: ...


class Drive(Protocol):
    """The electric motor drive of the offline generator set-up (paper Fig. 7)."""

    def set_speed_rad_s(self, speed_rad_s: float) -> None: ...

    def release(self) -> None:
        """No speed imposed: the shaft turns freely (the regenerative set-up)."""

    def status(self) -> DriveStatus: ...


class SensorStream(Protocol):
    @property
    def streaming(self) -> bool: ...

    def start(self, rate_hz: float) -> None:
        """Start acquisition; samples are numbered from 0."""

    def stop(self) -> None: ...

    def blocks(self, timeout_s: float = 2.0) -> Iterator[SensorBlock]:
        """Blocks in order while streaming; raises NodeLost if none come for timeout_s."""


class Rig(Protocol):
    identity: RigIdentity
    limits: RigLimits

    @property
    def actuator(self) -> Actuator: ...

    @property
    def load_bank(self) -> LoadBank: ...

    @property
    def drive(self) -> Drive: ...

    @property
    def sensors(self) -> SensorStream: ...

    @property
    def time_s(self) -> float:
        """Rig time: the sensor node's clock, seconds."""

    def wait_s(self, duration_s: float) -> None:
        """Let `duration_s` of rig time pass. While streaming, blocks must be consumed:
        a simulated rig runs only as far ahead as the host has buffered (about 6 s)."""

    def make_safe(self) -> None:
        """Hold the actuator, open the load, release the drive, stop acquisition."""

    def emergency_stop(self, reason: str = "SOFTWARE") -> None:
        """Every node to its safe state at once, with EMERGENCY_STOP latched.

        reason: OPERATOR, INTERLOCK or SOFTWARE (HOST_ESTOP.reason)."""

    def clear_faults(self) -> None: ...

    def events(self) -> list[RigEvent]:
        """Events since the last call, oldest first."""

    @property
    def frames_received(self) -> int:
        """Frames read from the bus since connecting (error frames excepted)."""

    @property
    def frames_sent(self) -> int:
        """Frames sent on the bus since connecting."""

    def between_frames(self, action: Callable[[], T]) -> tuple[T, int, int]:
        """`action()` run at an instant between two frames: (its result, frames received,
        frames sent then); a trace switches files there (daq/can_trace.py)."""

    def close(self) -> None: ...
