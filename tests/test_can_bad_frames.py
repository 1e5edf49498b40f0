"""Malformed frames and out-of-range values are reported as events, never recorded as
data (docs/can-protocol.md, "Bus and frames", "Sensor stream")."""

from __future__ import annotations

import can
import numpy as np

from daq.bus import open_bus
from daq.channels import CHANNEL_NAMES
from daq.codec import Codec
from daq.sim import Realism
from tests.sim_rig import simulated_rig, take


def _frame(frame_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=frame_id, data=data, is_fd=True, is_extended_id=False)


def _rogue_frames(codec: Codec) -> list[can.Message]:
    layout = codec.sensor
    counts = np.full((1, 3, len(CHANNEL_NAMES)), 1234)
    went_back = layout.pack(np.array([0]), np.array([3]), counts)[0].tobytes()
    empty = layout.pack(np.array([10**6]), np.array([0]), counts)[0].tobytes()
    bad_state = bytearray(codec.encode("ACT_HEARTBEAT", counter=1, state="IDLE", faults=0, node_time_s=0.0).data)
    bad_state[1] = 9
    return [
        _frame(layout.frame_id, bytes(8)),          # wrong length
        _frame(layout.frame_id, went_back),         # sample_index goes back
        _frame(layout.frame_id, empty),             # n_samples 0
        _frame(0x181, bytes(5)),                    # ACT_STATUS, wrong length
        _frame(0x555, bytes(8)),                    # unknown id
        _frame(0x701, bytes(bad_state)),            # ACT_HEARTBEAT, state not in its table
    ]


def test_bad_frames_and_out_of_range_samples_are_reported_not_recorded():
    realism = Realism(offset={"torque_nm": 25.0})  # beyond the +-20 N*m transducer: on the rail
    with simulated_rig(realism=realism) as (sim, rig, config):
        rig.sensors.start(10_000)
        blocks = take(rig, 3_000)
        rogue = open_bus(config)
        for frame in _rogue_frames(Codec()):
            rogue.send(frame)
        blocks += take(rig, 3_000)
        rig.sensors.stop()
        rogue.shutdown()
        events = rig.events()
        assert rig.actuator.status().state.name == "IDLE"  # the bad heartbeat changed nothing
    malformed = [e.message for e in events if e.kind == "malformed"]
    assert len(malformed) == 5, malformed
    out_of_range = [e for e in events if e.kind == "out_of_range"]
    assert any("ACT_HEARTBEAT.state" in e.message for e in out_of_range)
    assert {e.data["channel"] for e in out_of_range if "channel" in e.data} == {"torque_nm"}
    position = 0
    for block in blocks:
        assert block.first_sample == position and block.missing_before == 0
        position = block.end_sample
        assert np.all(np.isnan(block.channels["torque_nm"]))
        for name in CHANNEL_NAMES:
            if name != "torque_nm":
                assert np.all(np.isfinite(block.channels[name]))
    assert not any(e.kind == "gap" for e in events)
