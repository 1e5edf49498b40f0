"""A simulated rig on its own virtual CAN channel with the host connected: for the CAN tests."""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from daq.bus import BusConfig
from daq.can_rig import CanRig
from daq.channels import CHANNEL_NAMES
from daq.hal import SensorBlock
from daq.sim import SimulatedRig

_channels = itertools.count()


@contextmanager
def simulated_rig(calibration=None, **sim_options) -> Iterator[tuple[SimulatedRig, CanRig, BusConfig]]:
    config = BusConfig(channel=f"test-can-{next(_channels)}")
    with SimulatedRig(config, **sim_options) as sim:
        rig = CanRig.open(config, calibration=calibration)
        try:
            yield sim, rig, config
        finally:
            rig.close()


def take(rig: CanRig, n_samples: int) -> list[SensorBlock]:
    """Blocks until at least n_samples have arrived (the stream must be running)."""
    blocks, total = [], 0
    for block in rig.sensors.blocks():
        blocks.append(block)
        total += block.n_samples
        if total >= n_samples:
            break
    return blocks


def until(condition: Callable[[], bool], timeout_s: float = 10.0) -> None:
    """Poll until condition() holds; the timeout only keeps a broken test from hanging."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.005)


class Truth:
    """Collects what the simulated sensor node sampled, before measurement."""

    def __init__(self) -> None:
        self.parts: list[tuple[int, dict[str, np.ndarray]]] = []

    def __call__(self, first_sample: int, values) -> None:
        self.parts.append((first_sample, {name: values[name].copy() for name in CHANNEL_NAMES}))

    def channel(self, name: str, first: int, end: int) -> np.ndarray:
        starts = [first_sample for first_sample, _ in self.parts]
        assert starts[0] == 0
        series = np.concatenate([values[name] for _, values in self.parts])
        return series[first:end]
