"""A consumer that falls behind: the simulated rig waits instead of losing data, and
commands still get through (daq/can_link.py; docs/can-protocol.md, "Simulated rig")."""

from __future__ import annotations

import time

from daq import can_link
from daq.hal import ActuatorState
from daq.sim.rig import BLOCK_S, LEAD_S
from tests.sim_rig import simulated_rig, take, until


def test_a_slow_consumer_holds_the_simulated_rig_back_without_loss(monkeypatch):
    monkeypatch.setattr(can_link, "PENDING_FRAMES_ACK", 300)
    monkeypatch.setattr(can_link, "PENDING_FRAMES_MAX", 600)
    with simulated_rig() as (sim, rig, _):
        rig.sensors.start(10_000)
        rig.actuator.sine(2.0, 0.005)
        link = rig._link
        until(lambda: sim.sensor.samples_streamed > 3 * can_link.PENDING_FRAMES_ACK)
        time.sleep(0.5)  # nobody reads the stream meanwhile
        assert sim.time_s - link.acked_s <= LEAD_S + 2 * BLOCK_S
        rig.actuator.hold()  # answered although the stream is not being read
        assert rig.actuator.status().state is ActuatorState.HOLDING
        streamed = sim.sensor.samples_streamed
        blocks = take(rig, streamed)
        rig.sensors.stop()
        events = rig.events()
    assert link.dropped_frames == 0
    assert all(b.missing_before == 0 for b in blocks)
    assert not [e for e in events if e.kind in ("gap", "host_overrun")]
