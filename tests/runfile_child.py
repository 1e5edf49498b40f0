"""A recording process for the crash tests: streams blocks into a run file, then waits.

Usage: python -m tests.runfile_child PATH BLOCKS BLOCK_SAMPLES
Block b holds the value b * BLOCK_SAMPLES + i in every channel (i = sample in block), with
one gap of 7 samples after the first block. After each block it prints "appended <n>",
the number of samples appended so far; after the last it sleeps until killed, never
calling flush() or close(): whatever reaches the file got there by the writer's own flush.
"""

from __future__ import annotations

import sys
import time
from datetime import UTC, datetime

import numpy as np

from daq.channels import CHANNEL_NAMES
from daq.runfile import RunWriter

GAP_SAMPLES = 7


def block_values(block: int, block_samples: int) -> np.ndarray:
    return block * block_samples + np.arange(block_samples, dtype=np.float64)


def main(path: str, blocks: int, block_samples: int) -> None:
    writer = RunWriter(
        path, run_id="killed", campaign_id="crash", kind="sine",
        conditions={"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": 20.0, "accumulator_l": 0.32},
        sample_rate_hz=10_000.0, started_utc=datetime.now(UTC),
    )
    for b in range(blocks):
        values = block_values(b, block_samples)
        first_seq = None if b != 1 else writer.next_seq + GAP_SAMPLES
        writer.append({name: values for name in CHANNEL_NAMES}, first_seq)
        print(f"appended {(b + 1) * block_samples}", flush=True)
    while True:
        time.sleep(60)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
