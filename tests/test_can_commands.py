"""Commands through the HAL to the simulated nodes and their answers (docs/can-protocol.md,
"Commands and answers", "Faults", "Actuator", "Load bank", "Drive")."""

from __future__ import annotations

import numpy as np
import pytest

from daq.hal import (
    ActuatorState,
    CommandRejected,
    DriveState,
    Fault,
    LimitError,
    LoadBankState,
    SensorState,
)
from tests.sim_rig import Truth, simulated_rig, take, until


def test_limits_refuse_before_anything_is_sent():
    with simulated_rig() as (sim, rig, _):
        rig.events()
        with pytest.raises(LimitError, match="velocity_max_m_s"):
            rig.actuator.sine(10.0, 0.05)
        with pytest.raises(LimitError, match="displacement_max_m"):
            rig.actuator.profile(np.linspace(0.0, 0.15, 100), 100)
        with pytest.raises(LimitError, match="generator_speed_max_rad_s"):
            rig.drive.set_speed_rad_s(230.0)
        assert not [e for e in rig.events() if e.kind == "command"]
        assert sim.actuator.last_result.name == "NONE"


def test_a_second_sine_is_refused_until_the_first_is_stopped():
    with simulated_rig() as (_, rig, __):
        rig.actuator.sine(1.0, 0.01)
        with pytest.raises(CommandRejected, match="REJECTED_STATE"):
            rig.actuator.sine(1.0, 0.02)
        rig.actuator.stop()
        until(lambda: rig.actuator.status().state is ActuatorState.IDLE)
        assert abs(rig.actuator.status().position_m) < 1e-5
        rig.actuator.sine(1.0, 0.02)


def test_emergency_stop_latches_until_cleared():
    with simulated_rig() as (_, rig, __):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.actuator.sine(1.0, 0.01)
        rig.emergency_stop()
        until(lambda: Fault.EMERGENCY_STOP in rig.actuator.status().faults)
        assert rig.actuator.status().state is ActuatorState.HOLDING
        assert rig.load_bank.status().state is LoadBankState.OPEN_CIRCUIT
        with pytest.raises(CommandRejected, match="REJECTED_FAULT"):
            rig.actuator.sine(1.0, 0.01)
        rig.clear_faults()
        rig.actuator.sine(1.0, 0.01)


def test_make_safe_stops_the_stream_holds_and_opens():
    with simulated_rig() as (sim, rig, _):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(10_000)
        rig.actuator.sine(2.0, 0.005)
        take(rig, 2_000)
        rig.make_safe()
        rig.wait_s(0.1)
        assert rig.actuator.status().state is ActuatorState.HOLDING
        assert rig.load_bank.status().resistance_ohm is None
        assert not rig.sensors.streaming and sim.sensor.state == SensorState.IDLE.name


def test_a_profile_is_uploaded_and_played():
    rate_hz, truth = 1000, Truth()
    t = np.arange(2 * rate_hz) / rate_hz
    profile = 0.01 * np.sin(2 * np.pi * t) * np.sin(np.pi * t / 2) ** 2
    with simulated_rig(truth_sink=truth) as (sim, rig, _):
        rig.sensors.start(1000)
        rig.actuator.profile(profile, rate_hz)
        until(lambda: rig.actuator.status().state is ActuatorState.IDLE)
        rig.sensors.stop()
    played = np.concatenate([values["displacement_m"] for _, values in truth.parts])
    assert np.max(played) == pytest.approx(np.max(profile), abs=2e-4)
    assert np.min(played) == pytest.approx(np.min(profile), abs=2e-4)


def test_the_drive_ramps_to_its_set_point_and_releases():
    with simulated_rig() as (_, rig, __):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.drive.set_speed_rad_s(100.0)
        rig.wait_s(1.0)
        status = rig.drive.status()
        assert status.state is DriveState.SPEED_CONTROL
        assert status.speed_rad_s == pytest.approx(100.0, abs=0.5)
        assert status.torque_nm > 0.5
        assert rig.load_bank.status().current_a > 0.5
        rig.drive.release()
        rig.wait_s(1.0)
        assert rig.drive.status().state is DriveState.RELEASED


def test_hidden_overrides_change_the_physics_only():
    speeds = []
    for overrides in ({}, {"c_v_nm_s_rad": 0.05}):
        with simulated_rig(hidden_overrides=overrides) as (_, rig, __):
            rig.load_bank.set_resistance_ohm(20.0)
            rig.actuator.sine(1.0, 0.025)
            rig.sensors.start(1000)  # the recording starts from rest with the motion (reproducible)
            speed = np.concatenate([b.channels["speed_rad_s"] for b in take(rig, 5000)])
            speeds.append(np.mean(speed[2000:5000]))  # three whole cycles after two of spin-up
            assert "c_v_nm_s_rad" not in repr(vars(rig))
    assert speeds[1] < 0.95 * speeds[0]
