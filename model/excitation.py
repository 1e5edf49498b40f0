"""What drives the piston: the paper's sinusoid, a measured displacement series, an
ISO 8608 random road, or holding still. Each gives displacement, velocity and
acceleration on a time grid (displacement from mid-stroke, + = compression)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model.compiled import jit, jit_sums
from model.differentiate import DEFAULT_CUTOFF_HZ, smooth_derivatives


@dataclass(frozen=True)
class Sine:
    """The paper's excitation (Eqs 1-3): v = v_i sin(2 pi f t), v_i = 2 pi f S.

    Integrating from mid-stroke would leave a mean offset of S; the displacement that has
    this velocity and is centred on mid-stroke is x = -S cos(2 pi f t): the piston starts
    at rest, extended by S, and compresses first.
    """

    frequency_hz: float
    amplitude_m: float

    def __post_init__(self) -> None:
        if not self.frequency_hz > 0:
            raise ValueError(f"frequency_hz must be > 0, got {self.frequency_hz}")
        if not 0 < self.amplitude_m <= 0.1:
            raise ValueError(f"amplitude_m must be in (0, 0.1] m (the stroke is +-100 mm), got {self.amplitude_m}")

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        x, v, a = np.empty(t.shape), np.empty(t.shape), np.empty(t.shape)
        _sample_sine(np.ascontiguousarray(t).reshape(-1), 2.0 * math.pi * self.frequency_hz, self.amplitude_m,
                     x.reshape(-1), v.reshape(-1), a.reshape(-1))
        return x, v, a


@jit
def _sample_sine(t, w, s, x, v, a) -> None:
    """x = -S cos(w t), v = S w sin(w t), a = S w^2 cos(w t) in one compiled pass: the
    compiler takes each sample's cosine and sine in one sincos call, and no temporaries."""
    for k in range(t.size):
        phase = w * t[k]
        cos = math.cos(phase)
        x[k] = -s * cos
        v[k] = s * w * math.sin(phase)
        a[k] = (s * w * w) * cos


@dataclass(frozen=True)
class MeasuredDisplacement:
    """A recorded displacement series drives the model (for validation against a run).

    Velocity and acceleration come from model/differentiate.py (zero-phase low-pass, then
    central differences); between samples the series is linear.
    """

    time_s: np.ndarray = field(repr=False)
    displacement_m: np.ndarray = field(repr=False)
    cutoff_hz: float = DEFAULT_CUTOFF_HZ
    period_s: float | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float)
        if t.ndim != 1 or t.size != np.asarray(self.displacement_m).size or t.size < 16:
            raise ValueError("time_s and displacement_m must be 1-D arrays of equal length >= 16")
        if np.any(np.diff(t) <= 0):
            raise ValueError("time_s must be strictly increasing")

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ts = np.asarray(self.time_s, dtype=float)
        rate = (ts.size - 1) / (ts[-1] - ts[0])
        xs, vs, accs = smooth_derivatives(self.displacement_m, rate, self.cutoff_hz)
        tt = np.asarray(t) + ts[0]
        return np.interp(tt, ts, xs), np.interp(tt, ts, vs), np.interp(tt, ts, accs)


ISO8608_CLASSES = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6, "F": 16384e-6}
"""Geometric-mean displacement PSD G_d(n0) (m3) at n0 = 0.1 cycles/m, ISO 8608:2016."""


@dataclass(frozen=True)
class RoadProfile:
    """An ISO 8608 random road, G_d(n) = G_d(n0) (n/n0)^-2, as a sum of harmonics with
    seeded random phases, traversed at a constant vehicle speed.

    The rig drives the absorber directly, so the road elevation band-limited to
    band_hz (default 0.5-20 Hz: no static offset, nothing above the actuator's
    bandwidth) is taken as the piston displacement. A quarter-car filter between road and
    absorber is the natural refinement; the paper calls road inputs its next step.
    """

    road_class: str = "C"
    speed_m_s: float = 20.0
    seed: int = 0
    band_hz: tuple[float, float] = (0.5, 20.0)
    n_harmonics: int = 400
    period_s: float | None = None

    def __post_init__(self) -> None:
        if self.road_class not in ISO8608_CLASSES:
            raise ValueError(f"road_class must be one of {sorted(ISO8608_CLASSES)}, got {self.road_class!r}")
        if not self.speed_m_s > 0:
            raise ValueError(f"speed_m_s must be > 0, got {self.speed_m_s}")

    def _harmonics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n0 = 0.1
        lo, hi = (f / self.speed_m_s for f in self.band_hz)
        dn = (hi - lo) / self.n_harmonics
        n = lo + dn * (np.arange(self.n_harmonics) + 0.5)
        amp = np.sqrt(2.0 * ISO8608_CLASSES[self.road_class] * (n / n0) ** -2 * dn)
        phase = np.random.default_rng(self.seed).uniform(0.0, 2.0 * math.pi, n.size)
        return 2.0 * math.pi * n * self.speed_m_s, amp, phase

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x = sum_j A_j cos(w_j t + phi_j), v = dx/dt, a = dv/dt, by _sample_harmonics."""
        w, amp, phase = self._harmonics()
        t = np.asarray(t, dtype=float)
        x, v, a = np.empty(t.shape), np.empty(t.shape), np.empty(t.shape)
        _sample_harmonics(np.ascontiguousarray(t).reshape(-1), w, amp, phase, x.reshape(-1), v.reshape(-1),
                          a.reshape(-1))
        return x, v, a


ROTATED_SAMPLES = 512
"""Samples per run of the phasor recurrence: each run starts from phasors taken exactly
(a cosine and a sine per harmonic), so its round-off grows over this many rotations at
most (about 1e-13 of the amplitude) and never accumulates along the run."""


@jit_sums
def _sample_harmonics(t, w, amp, phase, x, v, a) -> None:
    """sum_j A_j cos(w_j t + phi_j) and its two derivatives at each t, in runs of
    ROTATED_SAMPLES: each harmonic's phasor exp(i(w_j t + phi_j)) is taken exactly at a
    run's first sample, then rotated by exp(i w_j h) from sample to sample, h the run's
    step (one complex product per harmonic and sample in place of a cosine and a sine,
    and the products vectorise across harmonics). A run whose times are not a uniform
    grid to within their own round-off (or a time step of 1e-9 h) takes every phasor
    exactly at every sample: the direct sum, the same values."""
    zr, zi = np.empty(w.size), np.empty(w.size)
    cr, ci = np.empty(w.size), np.empty(w.size)
    amp_w, amp_w2 = amp * w, amp * w * w
    for first in range(0, t.size, ROTATED_SAMPLES):
        end = min(first + ROTATED_SAMPLES, t.size)
        h = (t[end - 1] - t[first]) / max(end - 1 - first, 1)
        uniform = _is_uniform(t, first, end, h)
        for j in range(w.size):
            cr[j], ci[j] = math.cos(w[j] * h), math.sin(w[j] * h)
        for k in range(first, end):
            if k == first or not uniform:
                for j in range(w.size):
                    arg = w[j] * t[k] + phase[j]
                    zr[j], zi[j] = math.cos(arg), math.sin(arg)
                x[k], v[k], a[k] = _sum_harmonics(zr, zi, amp, amp_w, amp_w2)
            else:
                x[k], v[k], a[k] = _rotate_and_sum(zr, zi, cr, ci, amp, amp_w, amp_w2)


@jit_sums
def _sum_harmonics(zr, zi, amp, amp_w, amp_w2):
    """sum_j A_j cos, -sum_j A_j w_j sin and -sum_j A_j w_j^2 cos of the phasors zr + i zi."""
    sx = sv = sa = 0.0
    for j in range(zr.size):
        sx += amp[j] * zr[j]
        sv -= amp_w[j] * zi[j]
        sa -= amp_w2[j] * zr[j]
    return sx, sv, sa


@jit_sums
def _rotate_and_sum(zr, zi, cr, ci, amp, amp_w, amp_w2):
    """The phasors zr + i zi rotated by cr + i ci in place, then _sum_harmonics of them, in
    one loop over the harmonics (their arrays read once, which the compiler vectorises)."""
    sx = sv = sa = 0.0
    for j in range(zr.size):
        re, im = zr[j], zi[j]
        re_new = re * cr[j] - im * ci[j]
        im_new = re * ci[j] + im * cr[j]
        zr[j], zi[j] = re_new, im_new
        sx += amp[j] * re_new
        sv -= amp_w[j] * im_new
        sa -= amp_w2[j] * re_new
    return sx, sv, sa


@jit_sums
def _is_uniform(t, first, end, h):
    """Whether t[first:end] is first + (k - first) h to within 16 ulps of its times or
    1e-9 h, whichever is larger."""
    tolerance = max(1e-9 * abs(h), 16.0 * np.finfo(np.float64).eps * max(abs(t[first]), abs(t[end - 1])))
    for k in range(first, end):
        if abs(t[k] - (t[first] + (k - first) * h)) > tolerance:
            return False
    return True


@dataclass(frozen=True)
class Hold:
    """The piston held still at a position (open-circuit checks, offline runs)."""

    displacement_m: float = 0.0
    period_s: float | None = None

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.full_like(np.asarray(t, dtype=float), self.displacement_m)
        return x, np.zeros_like(x), np.zeros_like(x)


Excitation = Sine | MeasuredDisplacement | RoadProfile | Hold
