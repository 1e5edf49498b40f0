"""The simulated motor drive of the offline generator set-up (docs/can-protocol.md,
"Drive"; paper Fig. 7).

SET_SPEED ramps the imposed shaft speed at 200 rad/s^2 towards the set-point; RELEASE
(the safe state) ramps it to zero and then frees the shaft, so the hydraulic motor drives
the generator again.
"""

from __future__ import annotations

from collections.abc import Mapping

import can

from daq.codec import Codec
from daq.hal import CommandResult, DriveState
from daq.sim.node import Node

RAMP_RAD_S2 = 200.0


class DriveNode(Node):
    prefix = "DRIVE"
    safe_commands = frozenset({"RELEASE"})

    def __init__(self, codec: Codec):
        super().__init__(codec)
        self.speed_rad_s: float | None = None
        """What the simulator imposes: None leaves the shaft free."""
        self._setpoint_rad_s = 0.0
        self._releasing = False
        self._torque_nm = 0.0
        self._measured_speed_rad_s = 0.0

    @property
    def state(self) -> str:
        return (DriveState.RELEASED if self.speed_rad_s is None else DriveState.SPEED_CONTROL).name

    def execute(self, command: str, signals: Mapping[str, float]) -> CommandResult:
        if command == "RELEASE":
            self.go_safe()
        elif command == "SET_SPEED":
            if self.speed_rad_s is None:
                self.speed_rad_s = self._measured_speed_rad_s
            self._setpoint_rad_s = float(signals["speed_rad_s"])
            self._releasing = False
        else:
            return CommandResult.UNKNOWN_COMMAND
        return CommandResult.ACCEPTED

    def go_safe(self) -> None:
        self._setpoint_rad_s = 0.0
        self._releasing = self.speed_rad_s is not None

    def restart(self) -> None:
        """The shaft from rest: a speed set-point is ramped to again from zero; a release
        is complete."""
        self.speed_rad_s = None if self._releasing or self.speed_rad_s is None else 0.0
        self._releasing = False

    def ramp(self, duration_s: float) -> float | None:
        """The imposed speed for the next block of duration_s."""
        if self.speed_rad_s is None:
            return None
        step = RAMP_RAD_S2 * duration_s
        self.speed_rad_s += min(max(self._setpoint_rad_s - self.speed_rad_s, -step), step)
        if self._releasing and self.speed_rad_s == 0.0:
            self.speed_rad_s = None
            self._releasing = False
        return self.speed_rad_s

    def observe(self, speed_rad_s: float, torque_nm: float) -> None:
        self._measured_speed_rad_s, self._torque_nm = speed_rad_s, torque_nm

    def status(self) -> can.Message:
        return self.codec.encode_measurement(
            "DRIVE_STATUS", speed_rad_s=self._measured_speed_rad_s, torque_nm=self._torque_nm,
            speed_setpoint_rad_s=self._setpoint_rad_s, **self.status_tail())
