"""Figure data small enough to keep: series thinned to at most MAX_POINTS samples."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

MAX_POINTS = 2000


def thinned(series: Mapping[str, np.ndarray], max_points: int = MAX_POINTS) -> dict[str, np.ndarray]:
    """Every series (same length) at an even stride so that at most max_points remain."""
    n = len(next(iter(series.values())))
    stride = max(1, -(-n // max_points))
    return {name: np.asarray(values)[::stride] for name, values in series.items()}
