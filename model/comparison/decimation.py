"""How a run's recorded samples come down to the comparison grid (grid.py): the one choice
the two reports make apart.

- ``PICK`` (the diagnosis): every step-th sample, not averages, so the measurement noise
  stays white with the per-sample standard deviation noise.py estimates, which the
  diagnosis's NRMSE weights and significance tests assume;
- ``BLOCK_MEAN`` (the validation report): the mean of each block of step samples, an
  anti-alias filter that leaves 0.5-2 Hz signals and their harmonics unchanged and keeps
  noise out of the figures and the peak values. Grid sample k is then the block's centre,
  and the drive is sampled there, so predicted sample k is still measured sample k. A
  block with a sample missing is left out.

With a step of one sample (a run at 1 kHz or below) the two are the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from enum import Enum

import numpy as np

from model.comparison.measured_run import MeasuredRun


class Decimation(Enum):
    """How the recorded samples come down to the grid (see the module)."""

    PICK = "pick"
    BLOCK_MEAN = "block mean"

    def span(self, step: int) -> int:
        """Recorded samples a grid sample covers beyond its first."""
        return 0 if self is Decimation.PICK else step - 1


def decimated(run: MeasuredRun, names: Sequence[str], step: int, decimation: Decimation,
              ) -> tuple[int, np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Grid size, each value's grid index, the values of channels names, and which are on the grid."""
    seq = run.sequence()
    if decimation is Decimation.PICK:
        n_grid = int(seq[-1]) // step + 1
        return n_grid, seq // step, {c: np.asarray(run.channels[c], dtype=float) for c in names}, seq % step == 0
    n_grid = (int(seq[-1]) + 1) // step
    return (n_grid, *_block_means(seq, {c: run.channels[c] for c in names}, step, n_grid))


def _block_means(seq: np.ndarray, channels: Mapping[str, np.ndarray], step: int, n_blocks: int,
                 ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Block index, each channel's block means and which blocks are whole (every sample recorded)."""
    block = seq // step
    inside = block < n_blocks
    counts = np.bincount(block[inside], minlength=n_blocks)
    means = {c: np.bincount(block[inside], np.asarray(v, dtype=float)[inside], minlength=n_blocks) / np.maximum(counts, 1)
             for c, v in channels.items()}
    return np.arange(n_blocks), means, counts == step
