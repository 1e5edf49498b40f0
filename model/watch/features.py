"""A cycle's residual reduced to a few numbers per channel: its mean and the in-phase and
quadrature parts of its first harmonics of the excitation.

The excitation drives the rig at one frequency, so a change in the rig shows in each
channel's residual (measured - predicted, model/comparison/convention.py) as a shift of
its cycle mean and of its response at the excitation's harmonics; 10 kHz measurement
noise spreads over every frequency and is averaged down by the projection. The features
are the least-squares coefficients of r(t) = a0 + sum_h (a_h cos(h w t) + b_h sin(h w t))
over the cycle's compared samples (a samples' gap leaves the fit well defined). The
second harmonic is kept beside the first: the check valves rectify the piston's flow, so
the motor's flow, speed, voltage and current swing at twice the excitation frequency, and
the mechanisms that act on them (friction, leakage, the rectifier's drop) differ there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

HARMONICS = (1, 2)
"""The excitation's harmonics each channel's residual is projected on."""


def feature_names(channels: Sequence[str], harmonics: Sequence[int] = HARMONICS) -> tuple[str, ...]:
    """'channel:mean', 'channel:h1_in', 'channel:h1_quad', ... in the order features() returns."""
    parts = ["mean"] + [f"h{h}_{part}" for h in harmonics for part in ("in", "quad")]
    return tuple(f"{c}:{p}" for c in channels for p in parts)


def per_channel(harmonics: Sequence[int] = HARMONICS) -> int:
    """Features per channel."""
    return 1 + 2 * len(harmonics)


def features(phase_rad: np.ndarray, values: Mapping[str, np.ndarray], channels: Sequence[str],
             harmonics: Sequence[int] = HARMONICS) -> np.ndarray:
    """The features of each channel's values at the excitation phases phase_rad (rad, 0 at
    the cycle's start), channel after channel (feature_names' order), in the channels' units."""
    columns = [np.ones_like(phase_rad)]
    for h in harmonics:
        columns += [np.cos(h * phase_rad), np.sin(h * phase_rad)]
    design = np.column_stack(columns)
    data = np.column_stack([values[c] for c in channels])
    coefficients, *_ = np.linalg.lstsq(design, data, rcond=None)
    return np.asarray(coefficients.T.reshape(-1))
