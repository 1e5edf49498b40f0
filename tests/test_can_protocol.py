"""The CAN protocol's definitions agree with each other: DBC, codec, HAL enums, channel
contract, bus-load arithmetic, bus configuration (docs/can-protocol.md)."""

from __future__ import annotations

import can
import numpy as np
import pytest

from daq import busload, hal
from daq.bus import BusConfig, open_bus
from daq.channels import ADC_MAX_COUNT, CHANNEL_NAMES
from daq.codec import BadFrame, Codec


@pytest.fixture(scope="module")
def codec() -> Codec:
    return Codec()


@pytest.mark.parametrize(("message", "enum"), [
    ("ACT_HEARTBEAT", hal.ActuatorState), ("LB_HEARTBEAT", hal.LoadBankState),
    ("DRIVE_HEARTBEAT", hal.DriveState), ("SENSOR_HEARTBEAT", hal.SensorState),
])
def test_state_tables_match_the_hal(codec, message, enum):
    choices = codec.database.get_message_by_name(message).get_signal_by_name("state").choices
    assert {int(k): str(v) for k, v in choices.items()} == {e.value: e.name for e in enum}


def test_command_results_match_the_hal(codec):
    for status in ("ACT_STATUS", "LB_STATUS", "DRIVE_STATUS", "SENSOR_STATUS"):
        choices = codec.database.get_message_by_name(status).get_signal_by_name("last_result").choices
        assert {int(k): str(v) for k, v in choices.items()} == {e.value: e.name for e in hal.CommandResult}


def test_every_frame_is_can_fd_and_fits(codec):
    for message in codec.database.messages:
        assert message.is_fd and not message.is_extended_frame
        assert message.length in (8, 12, 64)
        assert max(s.start + s.length for s in message.signals) <= 8 * message.length


def test_sensor_frame_carries_every_channel_three_times(codec):
    message = codec.database.get_message_by_name("SENSOR_DATA")
    for k in range(3):
        for name in CHANNEL_NAMES:
            assert message.get_signal_by_name(f"s{k}_{name}_counts").length == 14
    assert codec.sensor.samples_per_frame == 3


def test_fast_sensor_packing_agrees_with_cantools(codec):
    rng = np.random.default_rng(1)
    counts = rng.integers(0, ADC_MAX_COUNT + 1, (5, 3, len(CHANNEL_NAMES)))
    index = np.array([0, 3, 6, 2**32 - 4, 99])
    sizes = np.array([3, 3, 1, 2, 3])
    rows = codec.sensor.pack(index, sizes, counts)
    message = codec.database.get_message_by_name("SENSOR_DATA")
    for row, i, n, c in zip(rows, index, sizes, counts):
        decoded = message.decode(row.tobytes())
        assert decoded["sample_index"] == i and decoded["n_samples"] == n
        assert [decoded[f"s{k}_{name}_counts"] for k in range(3) for name in CHANNEL_NAMES] == c.ravel().tolist()
        assert message.encode(decoded) == row.tobytes()
    back_index, back_sizes, back_counts = codec.sensor.unpack(rows)
    assert (back_index == index).all() and (back_sizes == sizes).all() and (back_counts == counts).all()


def test_encode_refuses_out_of_range_values_naming_the_signal(codec):
    with pytest.raises(ValueError, match="amplitude_m"):
        codec.encode("ACT_COMMAND", command="SINE", counter=1, frequency_hz=1.0, amplitude_m=0.2)


def test_decode_reports_wrong_length_unknown_id_and_invalid_choice(codec):
    with pytest.raises(BadFrame, match="data bytes") as wrong_length:
        codec.decode(can.Message(arbitration_id=0x191, data=bytes(4), is_fd=True, is_extended_id=False))
    assert wrong_length.value.kind == "malformed"
    with pytest.raises(BadFrame, match="unknown frame id") as unknown:
        codec.decode(can.Message(arbitration_id=0x555, data=bytes(8), is_fd=True, is_extended_id=False))
    assert unknown.value.kind == "malformed"
    heartbeat = bytearray(codec.encode("ACT_HEARTBEAT", counter=1, state="IDLE", faults=0, node_time_s=1.0).data)
    heartbeat[1] = 9
    with pytest.raises(BadFrame, match="state") as invalid:
        codec.decode(can.Message(arbitration_id=0x701, data=heartbeat, is_fd=True, is_extended_id=False))
    assert invalid.value.kind == "out_of_range"


def test_bus_load_fits_at_the_documented_rates():
    traffic = {busload.worst_case_bits(64): 10_000 / 3, busload.worst_case_bits(12): 200,
               busload.worst_case_bits(8): 500}
    assert busload.load(traffic, 1e6, 5e6) == pytest.approx(0.607, abs=0.001)
    assert busload.load(traffic, 1e6, 2e6) > 1.0


def test_stuff_bits_follow_the_rule():
    assert busload.stuff_bits(np.zeros(5, np.uint8)) == 1
    assert busload.stuff_bits(np.array([0] * 5 + [1] * 4, np.uint8)) == 2  # the stuff bit starts a run
    assert busload.stuff_bits(np.tile(np.array([0, 1], np.uint8), 20)) == 0
    exact = busload.frame_bits(0x200, bytes(64))
    worst = busload.worst_case_bits(64)
    assert busload.unstuffed_bits(64).data < exact.data <= worst.data


def test_bus_from_configuration_with_bit_timing_opens_virtual():
    config = BusConfig(channel="cfg-test", f_clock_hz=80_000_000)
    assert "CAN FD 1/5 Mbit/s" in config.describe()
    first, second = open_bus(config), open_bus(BusConfig(channel="cfg-test"))
    try:
        first.send(can.Message(arbitration_id=0x10, data=bytes(8), is_fd=True))
        assert second.recv(timeout=1.0).arbitration_id == 0x10
    finally:
        first.shutdown()
        second.shutdown()
