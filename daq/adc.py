"""ADC counts <-> physical values for the 14-bit DAQ (docs/can-protocol.md, "Sensor stream").

A channel's nominal transfer function maps count 0 to `Channel.low` and count
2**14 - 1 to `Channel.high` (daq/channels.py). A calibration then corrects the
transducer: physical = offset + gain * nominal. A count on either rail means the sensor
was out of range: its value is unknown, so it becomes NaN, never data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from daq.channels import ADC_BITS, ADC_MAX_COUNT, CHANNELS, Channel


@dataclass(frozen=True)
class ChannelCalibration:
    gain: float = 1.0
    offset: float = 0.0
    """In the channel's own unit."""


IDENTITY = ChannelCalibration()


def step(channel: Channel) -> float:
    """One count in the channel's unit (the quantisation step)."""
    return (channel.high - channel.low) / ADC_MAX_COUNT


def on_rail(counts: np.ndarray) -> np.ndarray:
    """True where a count sits on a rail: the sensor was out of range."""
    return (counts == 0) | (counts == ADC_MAX_COUNT)


def counts_to_physical(channel: Channel, counts: np.ndarray, calibration: ChannelCalibration = IDENTITY) -> np.ndarray:
    """Calibrated physical values of one channel; NaN where the count sits on a rail."""
    return counts_to_values(np.asarray(counts)[:, None], [channel], [calibration])[:, 0]


def counts_to_values(counts: np.ndarray, channels: Sequence[Channel],
                     calibrations: Sequence[ChannelCalibration]) -> np.ndarray:
    """Calibrated physical values from counts (n, channels); NaN where a count sits on a rail."""
    lows = np.array([c.low for c in channels])
    steps = np.array([step(c) for c in channels])
    gains = np.array([c.gain for c in calibrations])
    offsets = np.array([c.offset for c in calibrations])
    values = offsets + gains * (lows + counts * steps)
    values[on_rail(counts)] = np.nan
    return values


def physical_to_counts(values: np.ndarray, channels: Sequence[Channel] = CHANNELS,
                       effective_bits: int = ADC_BITS) -> np.ndarray:
    """What an ideal ADC with `effective_bits` reads from values (n, channels): rounded,
    clipped to the rails.

    Values beyond the range land on the rail they crossed; below ADC_BITS effective bits
    the lowest bits read zero (an in-range value never reads as a rail).
    """
    lows = np.array([c.low for c in channels])
    steps = np.array([step(c) for c in channels])
    counts = np.rint((np.asarray(values, dtype=np.float64) - lows) / steps)
    counts = np.clip(counts, 0, ADC_MAX_COUNT).astype(np.int64)
    lost_bits = ADC_BITS - effective_bits
    if lost_bits:
        in_range = (counts > 0) & (counts < ADC_MAX_COUNT)
        counts[in_range] = np.maximum((counts[in_range] >> lost_bits) << lost_bits, 1)
    return counts
