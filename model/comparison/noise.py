"""Measurement noise of a channel, estimated from the recorded samples alone.

The rig's signals are smooth at the 10 kHz sampling rate (the excitation is 0.5-2 Hz,
the fastest dynamics, valve openings, take milliseconds), so the second difference of a
recorded channel is, away from a few transients, its white noise: for independent noise
of standard deviation sigma, x[k+1] - 2 x[k] + x[k-1] has variance 6 sigma^2. The median
absolute deviation finds the bulk of these differences; their standard deviation within
five of those (the transients left out) is the estimate, since a median of quantised
differences moves in whole counts. A 14-bit ADC's rounding
is at least one count over sqrt(12); that floor is kept where the estimate falls below it
(a quiet, quantised channel's second difference is mostly exactly 0).
"""

from __future__ import annotations

import math

import numpy as np

MAD_TO_STD = 1.4826
"""Standard deviation of a normal variable per unit median absolute deviation."""
OUTLIER_LIMIT = 5.0
"""Second differences beyond this many robust deviations are transients, not noise."""


def noise_std(values: np.ndarray, quantisation_step: float = math.nan) -> float:
    """White-noise standard deviation of one channel, in its unit."""
    d2 = np.diff(np.asarray(values, dtype=float), 2)
    step = quantisation_step if math.isfinite(quantisation_step) else lattice_step(values)
    floor = step / math.sqrt(12.0)
    if d2.size < 3:
        return floor
    centre = float(np.median(d2))
    bulk = MAD_TO_STD * float(np.median(np.abs(d2 - centre)))
    inliers = d2[np.abs(d2 - centre) <= OUTLIER_LIMIT * max(bulk, step)]
    return max(float(np.std(inliers)) / math.sqrt(6.0), floor)


def lattice_step(values: np.ndarray) -> float:
    """The smallest step between distinct recorded values (one count, if quantised)."""
    distinct = np.unique(np.asarray(values, dtype=float))
    steps = np.diff(distinct)
    steps = steps[steps > 0]
    return float(steps.min()) if steps.size else 0.0
