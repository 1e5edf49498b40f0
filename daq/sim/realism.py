"""How imperfectly the simulated sensor node measures: noise, calibration errors,
resolution and lost frames (docs/can-protocol.md, "Simulated rig").

A transducer reads gain * true + offset + noise (its calibration error, unknown to the
host unless calibrated out); the 14-bit ADC then rounds and clips that to counts, with
`effective_bits` of them meaningful. Each SENSOR_DATA frame is lost with probability
`frame_loss`. Everything random in one recording draws from one generator seeded with
(`seed`, the recording's key): the run id the executor names, so a run measures the same
noise whenever and in whatever order it is recorded.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from daq.adc import physical_to_counts
from daq.channels import ADC_BITS, CHANNEL_BY_NAME, CHANNEL_NAMES, CHANNELS


@dataclass(frozen=True)
class Realism:
    noise_std: Mapping[str, float] = field(default_factory=dict)
    """Gaussian noise, standard deviation in each channel's unit."""
    gain: Mapping[str, float] = field(default_factory=dict)
    offset: Mapping[str, float] = field(default_factory=dict)
    """In each channel's unit."""
    effective_bits: int = ADC_BITS
    frame_loss: float = 0.0
    """Probability that a SENSOR_DATA frame never reaches the bus."""
    seed: int = 0

    def __post_init__(self) -> None:
        for table in ("noise_std", "gain", "offset"):
            for name in getattr(self, table):
                if name not in CHANNEL_BY_NAME:
                    raise ValueError(f"realism.{table}: unknown channel {name!r}; channels: {', '.join(CHANNEL_BY_NAME)}")
        if not 1 <= self.effective_bits <= ADC_BITS:
            raise ValueError(f"realism.effective_bits must be in [1, {ADC_BITS}], got {self.effective_bits}")
        if not 0.0 <= self.frame_loss < 1.0:
            raise ValueError(f"realism.frame_loss must be in [0, 1), got {self.frame_loss}")


class Measurement:
    """The sensor node's transducers and ADC under a Realism."""

    def __init__(self, realism: Realism, key: str = ""):
        self.realism = realism
        self.rng = np.random.default_rng(np.random.SeedSequence([realism.seed, zlib.crc32(key.encode())]))
        self._gain = np.array([realism.gain.get(name, 1.0) for name in CHANNEL_NAMES])
        self._offset = np.array([realism.offset.get(name, 0.0) for name in CHANNEL_NAMES])
        self._noise_std = np.array([realism.noise_std.get(name, 0.0) for name in CHANNEL_NAMES])
        self._noisy = bool(np.any(self._noise_std > 0))

    def counts(self, true_values: Mapping[str, np.ndarray]) -> np.ndarray:
        """Counts (n, channels) in the order of daq/channels.py."""
        values = np.column_stack([true_values[name] for name in CHANNEL_NAMES]) * self._gain + self._offset
        if self._noisy:
            values += self.rng.normal(0.0, 1.0, values.shape) * self._noise_std
        return physical_to_counts(values, CHANNELS, self.realism.effective_bits)

    def lost(self, n_frames: int) -> np.ndarray:
        """Which of the next n_frames frames are lost."""
        if self.realism.frame_loss == 0.0:
            return np.zeros(n_frames, dtype=bool)
        return self.rng.random(n_frames) < self.realism.frame_loss
