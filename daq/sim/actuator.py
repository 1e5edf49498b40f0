"""The simulated four-post simulator corner (docs/can-protocol.md, "Actuator").

SINE plays model.Sine (x = -A cos 2 pi f t, from rest at -A) after a positioning move
to -A; PROFILE_START plays the uploaded profile after a move to its first point. HOLD
decelerates and holds; STOP decelerates, returns to mid-stroke and idles. The safe
state is HOLD.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import can
import numpy as np

from daq.codec import Codec, SignalValue, numeric
from daq.hal import ActuatorState, CommandResult, RigLimits
from daq.sim.node import Node
from daq.sim.trajectory import (
    DECELERATION_M_S2,
    Decelerate,
    Play,
    Sampled,
    Trajectory,
    positioning,
)
from model import Sine
from model.differentiate import DEFAULT_CUTOFF_HZ, smooth_derivatives

PROFILE_POINTS_PER_FRAME = 30


class ActuatorNode(Node):
    prefix = "ACT"
    safe_commands = frozenset({"HOLD", "STOP"})

    def __init__(self, codec: Codec, sample_rate_hz: float, limits: RigLimits):
        super().__init__(codec)
        self.limits = limits
        self.trajectory = Trajectory(0.0, sample_rate_hz)
        self._state = ActuatorState.IDLE
        self._force_n = 0.0
        self._profile = np.zeros(0)
        self._profile_rate_hz = 0.0
        self._profile_received = np.zeros(0, dtype=bool)

    @property
    def state(self) -> str:
        return self._state.name

    def execute(self, command: str, signals: Mapping[str, float]) -> CommandResult:
        if command == "HOLD":
            self.go_safe()
        elif command == "STOP":
            self._decelerate_then(ActuatorState.STOPPING, to_mid_stroke=True)
        elif command in ("SINE", "PROFILE_START") and self._state not in (ActuatorState.IDLE, ActuatorState.HOLDING):
            return CommandResult.REJECTED_STATE
        elif command == "SINE":
            return self._start_sine(signals["frequency_hz"], signals["amplitude_m"])
        elif command == "PROFILE_START":
            return self._start_profile()
        else:
            return CommandResult.UNKNOWN_COMMAND
        return CommandResult.ACCEPTED

    def go_safe(self) -> None:
        self._decelerate_then(ActuatorState.HOLDING, to_mid_stroke=False)

    def profile_setup(self, frame_signals: Mapping[str, SignalValue]) -> None:
        """ACT_PROFILE_SETUP: a new, empty profile buffer."""
        signals = numeric(frame_signals)
        if self._state is ActuatorState.PROFILE:
            self.answer(int(signals["counter"]), CommandResult.REJECTED_STATE)
            return
        n_points = int(signals["n_points"])
        self._profile = np.zeros(n_points)
        self._profile_received = np.zeros(n_points, dtype=bool)
        self._profile_rate_hz = float(signals["sample_rate_hz"])
        self.answer(int(signals["counter"]), CommandResult.ACCEPTED)

    def profile_data(self, frame_signals: Mapping[str, SignalValue]) -> None:
        """ACT_PROFILE_DATA: up to 30 points; points beyond n_points are ignored."""
        signals = numeric(frame_signals)
        first = int(signals["first_point"])
        points = np.array([signals[f"point_{k:02d}_m"] for k in range(PROFILE_POINTS_PER_FRAME)])
        end = min(first + PROFILE_POINTS_PER_FRAME, len(self._profile))
        if first < end:
            self._profile[first:end] = points[: end - first]
            self._profile_received[first:end] = True

    def observe(self, force_n: float) -> None:
        """After each block: the force measured, and whether the motion has ended."""
        self._force_n = force_n
        if self.trajectory.settled and self._state in (ActuatorState.PROFILE, ActuatorState.STOPPING):
            self._state = ActuatorState.IDLE

    def status(self) -> can.Message:
        return self.codec.encode_measurement(
            "ACT_STATUS", position_m=self.trajectory.position_m, velocity_m_s=self.trajectory.velocity_m_s,
            force_n=self._force_n, profile_points=int(self._profile_received.sum()), **self.status_tail())

    def _start_sine(self, frequency_hz: float, amplitude_m: float) -> CommandResult:
        peak_velocity = 2 * math.pi * frequency_hz * amplitude_m
        if not (frequency_hz > 0 and 0 < amplitude_m <= self.limits.displacement_max_m
                and peak_velocity <= self.limits.velocity_max_m_s):
            return CommandResult.REJECTED_RANGE
        here = self.trajectory.position_m
        self.trajectory.plan(positioning(here, -amplitude_m) + [Play(Sine(frequency_hz, amplitude_m))])
        self._state = ActuatorState.SINE
        return CommandResult.ACCEPTED

    def _start_profile(self) -> CommandResult:
        if len(self._profile) == 0 or not self._profile_received.all():
            return CommandResult.REJECTED_PROFILE
        rate = self._profile_rate_hz
        x, v, a = smooth_derivatives(self._profile, rate, min(DEFAULT_CUTOFF_HZ, 0.4 * rate))
        if np.max(np.abs(x)) > self.limits.displacement_max_m or np.max(np.abs(v)) > self.limits.velocity_max_m_s:
            return CommandResult.REJECTED_RANGE
        here = self.trajectory.position_m
        self.trajectory.plan(positioning(here, float(x[0])) + [Sampled(rate, x, v, a)])
        self._state = ActuatorState.PROFILE
        return CommandResult.ACCEPTED

    def _decelerate_then(self, state: ActuatorState, to_mid_stroke: bool) -> None:
        x, v = self.trajectory.position_m, self.trajectory.velocity_m_s
        stopped_at = x + v * abs(v) / (2 * DECELERATION_M_S2)
        self.trajectory.plan([Decelerate(x, v)] + (positioning(stopped_at, 0.0) if to_mid_stroke else []))
        self._state = state
