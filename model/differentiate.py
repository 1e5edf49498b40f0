"""Robust derivatives of a measured displacement.

At 10 kHz a 14-bit displacement (0.2 m over 16383 counts: 12 um steps) differenced
sample to sample is mostly quantisation noise: a 12 um step in 0.1 ms reads as 0.12 m/s.
The signal is therefore low-pass filtered first, with a zero-phase Butterworth filter
(scipy.signal.sosfiltfilt, forward and backward, so no phase lag is introduced), and then
differentiated by central differences. The cut-off (30 Hz by default) sits well above
the excitation (0.5-2 Hz and its harmonics up to ~10 Hz) and far below the 5 kHz Nyquist.
"""

from __future__ import annotations

import numpy as np

DEFAULT_CUTOFF_HZ = 30.0


def smooth_derivatives(
    x: np.ndarray, sample_rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filtered displacement, velocity and acceleration of a uniformly sampled x."""
    x = np.asarray(x, dtype=float)
    if x.size < 16:
        raise ValueError(f"need at least 16 samples to differentiate, got {x.size}")
    nyquist = 0.5 * sample_rate_hz
    if not 0 < cutoff_hz < nyquist:
        raise ValueError(f"cutoff_hz must lie in (0, {nyquist}) Hz, got {cutoff_hz}")
    from scipy import (
        signal,  # imported here: scipy.signal takes a second to import, the CLI starts without it
    )

    sos = signal.butter(4, cutoff_hz / nyquist, output="sos")
    padlen = min(x.size - 1, int(3 * sample_rate_hz / cutoff_hz))
    xs = signal.sosfiltfilt(sos, x, padlen=padlen)
    dt = 1.0 / sample_rate_hz
    v = np.gradient(xs, dt)
    return xs, v, np.gradient(v, dt)
