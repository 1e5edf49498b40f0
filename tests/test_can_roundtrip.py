"""Simulated rig -> CAN -> host: the host's samples are the model's, within a
quantisation step, through calibration and decimation (docs/can-protocol.md, "Sensor stream")."""

from __future__ import annotations

import numpy as np
import pytest

from daq.adc import ChannelCalibration, step
from daq.channels import CHANNEL_BY_NAME, CHANNEL_NAMES
from daq.sim import Realism
from tests.sim_rig import Truth, simulated_rig, take

GAIN, OFFSET_PA = 1.02, 0.5e5


@pytest.mark.parametrize(("rate_hz", "calibrated"), [(10_000, False), (2_500, True)])
def test_host_samples_equal_the_model_within_a_quantisation_step(rate_hz, calibrated):
    truth = Truth()
    realism = Realism(gain={"p_motor_pa": GAIN}, offset={"p_motor_pa": OFFSET_PA}) if calibrated else Realism()
    calibration = {"p_motor_pa": ChannelCalibration(gain=1 / GAIN, offset=-OFFSET_PA / GAIN)} if calibrated else None
    with simulated_rig(calibration, realism=realism, truth_sink=truth) as (sim, rig, _):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(rate_hz)
        rig.actuator.sine(2.0, 0.02)
        blocks = take(rig, int(1.5 * rate_hz))
        rig.sensors.stop()
    assert all(b.missing_before == 0 and b.sample_rate_hz == rate_hz for b in blocks)
    first, end = blocks[0].first_sample, blocks[-1].end_sample
    assert first == 0
    for name in CHANNEL_NAMES:
        measured = np.concatenate([b.channels[name] for b in blocks])
        expected = truth.channel(name, first, end)
        scale = 1 / GAIN if calibrated and name == "p_motor_pa" else 1.0
        tolerance = 0.5 * step(CHANNEL_BY_NAME[name]) * scale * (1 + 1e-9)
        assert np.all(np.isfinite(measured)), name
        assert np.max(np.abs(measured - expected)) <= tolerance, name
    displacement = truth.channel("displacement_m", first, end)
    assert np.ptp(displacement) > 0.01  # the rig really moved
    assert blocks[-1].calibration["p_motor_pa"].gain == pytest.approx(1 / GAIN if calibrated else 1.0)


def test_noise_and_effective_bits_are_what_the_realism_says():
    truth = Truth()
    realism = Realism(noise_std={"p_motor_pa": 2e4}, effective_bits=12, seed=4)
    with simulated_rig(realism=realism, truth_sink=truth) as (sim, rig, _):
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(10_000)
        rig.actuator.sine(2.0, 0.02)
        blocks = take(rig, 10_000)
        rig.sensors.stop()
    end = blocks[-1].end_sample
    for name in CHANNEL_NAMES:
        channel = CHANNEL_BY_NAME[name]
        counts = (np.concatenate([b.channels[name] for b in blocks]) - channel.low) / step(channel)
        assert np.allclose(counts, 4 * np.round(counts / 4), atol=1e-6), name  # the 2 lowest bits read 0
    error = np.concatenate([b.channels["p_motor_pa"] for b in blocks]) - truth.channel("p_motor_pa", 0, end)
    assert np.std(error) == pytest.approx(2e4, rel=0.1)
