"""Heartbeats both ways (docs/can-protocol.md, "Heartbeats and timeouts"): a silent host
leaves the simulated actuator holding and the load open within the 100 ms timeout of rig
time; a silent node is declared lost by the host, judged by the other nodes' clocks."""

from __future__ import annotations

import threading
import time

import pytest

from daq.bus import BusConfig, open_bus
from daq.can_rig import CanRig
from daq.codec import Codec
from daq.hal import CommandRejected, Fault, NodeLost
from daq.sim.rig import BLOCK_S, HOST_TIMEOUT_S
from tests.sim_rig import simulated_rig, until


@pytest.mark.parametrize("realtime", [False, True])
def test_host_silence_holds_the_actuator_and_opens_the_load(realtime):
    with simulated_rig(realtime=realtime) as (sim, rig, config):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.actuator.sine(2.0, 0.005)
        rig.wait_s(0.6)
        assert rig.actuator.status().velocity_m_s != 0.0
        rig.close()  # the host heartbeat stops; the nodes are left running
        until(lambda: sim.host_losses)
        heard_s, lost_s = sim.host_losses[0]
        assert lost_s - heard_s <= HOST_TIMEOUT_S + BLOCK_S
        until(lambda: sim.actuator.trajectory.settled)
        assert sim.actuator.state == "HOLDING"
        assert sim.load_bank.state == "OPEN_CIRCUIT" and sim.load_bank.load_ohm is None
        for node in sim.nodes:
            assert node.faults & Fault.HOST_HEARTBEAT_LOST

        with CanRig.open(config) as again:  # the fault stays latched until cleared
            with pytest.raises(CommandRejected, match="REJECTED_FAULT"):
                again.actuator.sine(2.0, 0.005)
            again.clear_faults()
            again.actuator.sine(2.0, 0.005)


def _fake_nodes(config: BusConfig, silent: set[str], stop: threading.Event) -> None:
    """Four nodes' heartbeats, their clocks running ten times faster than the wall."""
    bus, codec = open_bus(config), Codec()
    states = {"ACT": "IDLE", "LB": "OPEN_CIRCUIT", "DRIVE": "RELEASED", "SENSOR": "IDLE"}
    node_time_s = 0.0
    while not stop.is_set():
        for prefix, state in states.items():
            if prefix not in silent:
                bus.send(codec.encode(f"{prefix}_HEARTBEAT", counter=1, state=state, faults=0, node_time_s=node_time_s))
        node_time_s += 0.02
        time.sleep(0.002)
    bus.shutdown()


def test_a_silent_node_is_declared_lost():
    config, silent, stop = BusConfig(channel="test-can-fake-nodes"), set(), threading.Event()
    nodes = threading.Thread(target=_fake_nodes, args=(config, silent, stop))
    nodes.start()
    try:
        with CanRig.open(config) as rig:
            silent.add("DRIVE")
            until(lambda: any(e.kind == "node_lost" and e.source == "drive" for e in rig.events()))
            with pytest.raises(NodeLost, match="drive"):
                rig.drive.release()
            with pytest.raises(NodeLost, match="drive"):
                rig.drive.status()
    finally:
        stop.set()
        nodes.join()
