"""The ISO 8608 road profile: its phasor recurrence against the direct sum of harmonics,
and its spectrum against ISO 8608's class limits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from model.excitation import ISO8608_CLASSES, RoadProfile

N0 = 0.1
"""ISO 8608's reference spatial frequency (cycles/m)."""


def direct_sum(road: RoadProfile, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The profile as the straightforward sum: a cosine and a sine per harmonic and sample."""
    w, amp, phase = road._harmonics()
    arg = np.multiply.outer(t, w) + phase
    return np.cos(arg) @ amp, -(np.sin(arg) @ (amp * w)), -(np.cos(arg) @ (amp * w * w))


@pytest.mark.parametrize("t", [
    np.arange(4001) / 10_000.0,
    np.arange(35_996_000, 36_000_001) / 10_000.0,  # the last 0.4 s of an hour
    np.linspace(0.0, 2.0, 3001),
    np.sort(np.random.default_rng(1).uniform(0.0, 2.0, 500)),  # not a grid: the direct sum
], ids=["grid", "an-hour-in", "linspace", "scattered"])
def test_recurrence_is_the_direct_sum_to_round_off(t):
    road = RoadProfile("C", 20.0, seed=5)
    for ours, direct in zip(road.sample(t), direct_sum(road, t)):
        scale = np.max(np.abs(direct))
        # round-off: that of w t itself at t = 3600 s (1e-11 of the phase), 1e-13 before
        assert np.max(np.abs(ours - direct)) <= (1e-10 if t[-1] > 100 else 1e-12) * scale


def test_a_block_is_the_same_samples_as_the_whole():
    road = RoadProfile("D", 15.0, seed=2)
    t = np.arange(3000) / 1000.0
    whole = road.sample(t)
    part = road.sample(t[1234:2345])
    for w, p in zip(whole, part):
        np.testing.assert_allclose(p, w[1234:2345], rtol=0, atol=1e-12 * np.max(np.abs(w)))


@pytest.mark.parametrize("road_class", sorted(ISO8608_CLASSES))
def test_spectrum_lies_in_its_iso_8608_class(road_class):
    """G_d(n) = G_d(n0) (n/n0)^-2 within the class's limits (half and twice its geometric
    mean at n0, ISO 8608:2016 Table 1), over the band the profile covers."""
    speed_m_s, fs_hz = 20.0, 100.0
    x = RoadProfile(road_class, speed_m_s, seed=0).sample(np.arange(int(100 * fs_hz)) / fs_hz)[0]
    f_hz, psd_m2_hz = welch(x, fs=fs_hz, nperseg=2048)
    n, g_d = f_hz / speed_m_s, psd_m2_hz * speed_m_s  # temporal to spatial: G_d(n) = S(f) V
    band = (f_hz > 1.0) & (f_hz < 19.0)
    g_n0 = np.exp(np.mean(np.log(g_d[band] * (n[band] / N0) ** 2)))
    mean = ISO8608_CLASSES[road_class]
    assert mean / 2 < g_n0 < 2 * mean
    assert g_n0 == pytest.approx(mean, rel=0.1)
    assert np.polyfit(np.log(n[band]), np.log(g_d[band]), 1)[0] == pytest.approx(-2.0, abs=0.1)
    assert np.all(g_d[f_hz > 25.0] < 1e-6 * g_d[band].min())  # nothing above the band
