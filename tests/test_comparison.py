"""model/comparison: one preparation onto the grid (picked samples for the diagnosis,
block means for the report), one window rule, and the report's runs it cannot compare
named as Unusable. Short synthetic runs; the predictions themselves are checked by
tests/test_report.py and tests/test_diagnose_*.py."""

from __future__ import annotations

import numpy as np
import pytest

from campaign.analysis.usable import Unusable
from campaign.report.run_comparison import compare_run
from daq.runfile import RunFile, write_run
from model import load_parameters
from model.comparison import nrmse, residual
from model.comparison.decimation import Decimation
from model.comparison.grid import prepare
from model.comparison.measured_run import MeasuredRun
from model.comparison.start import PHASES, Start
from model.comparison.window import comparison_window

RATE_HZ = 10_000.0


def _run(duration_s: float = 3.0, drop: slice | None = None) -> MeasuredRun:
    """1 Hz / 25 mm displacement, a speed ramp (its block means sit at the block centres),
    recorded from t0 = 2 s; drop: samples lost."""
    t = 2.0 + np.arange(int(duration_s * RATE_HZ)) / RATE_HZ
    channels = {"displacement_m": 0.025 * np.sin(2 * np.pi * t), "speed_rad_s": 10.0 * t}
    keep = np.ones(t.size, bool)
    if drop is not None:
        keep[drop] = False
    return MeasuredRun("r", "sine", t[keep], {c: v[keep] for c, v in channels.items()}, RATE_HZ, 20.0, 0.16, 1.0,
                       0.025)


def test_the_sign_convention_is_measured_minus_predicted():
    assert residual(np.array([3.0]), np.array([1.0]))[0] == 2.0
    assert nrmse(np.array([0.0, 4.0]), np.array([1.0, 5.0])) == pytest.approx(0.25)


def test_picked_samples_are_every_tenth_recorded_one_inside_the_edges():
    run = _run()
    grid = prepare(run, 1000.0, edge_s=0.05, channels=("speed_rad_s",))
    assert grid.rate_hz == 1000.0 and grid.start_s == 2.0
    edge = 500  # 0.05 s at 10 kHz
    expected = run.channels["speed_rad_s"][edge:run.time_s.size - edge:10]
    assert np.array_equal(grid.measured["speed_rad_s"], expected)
    assert np.array_equal(grid.index, np.arange(edge, run.time_s.size - edge, 10) // 10)


def test_block_means_are_compared_at_the_block_centres_and_drive_the_model_there():
    run = _run()
    grid = prepare(run, 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",))
    clock_s = grid.start_s + grid.time_s
    assert grid.start_s == pytest.approx(2.0 + 4.5 / RATE_HZ)
    assert grid.index.size == run.time_s.size // 10
    assert np.allclose(grid.measured["speed_rad_s"], 10.0 * clock_s, rtol=0, atol=1e-9)
    x = grid.drive[0][grid.index]
    inside = slice(200, -200)  # away from the filter's edges
    assert np.allclose(x[inside], 0.025 * np.sin(2 * np.pi * clock_s[inside]), rtol=0, atol=2e-6)


def test_a_gap_drops_only_its_samples_or_its_whole_blocks():
    run = _run(drop=slice(10_005, 10_012))  # samples 10005-10011 lost: one picked sample (10010), blocks 1000-1001
    picked = prepare(run, 1000.0, edge_s=0.0, channels=("speed_rad_s",))
    means = prepare(run, 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",))
    assert 1000 in picked.index and 1001 not in picked.index and picked.index.size == 3000 - 1
    assert {1000, 1001}.isdisjoint(means.index) and {999, 1002} <= set(means.index) and means.index.size == 3000 - 2


def test_the_window_is_every_compared_sample_or_the_settled_whole_cycles():
    measured = prepare(_run(), 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",))
    assert comparison_window(measured) == slice(0, measured.index.size)
    grid = prepare(_run(), 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",),
                   start=Start.SETTLED)
    settled = comparison_window(grid)
    assert settled.stop == grid.index.size - 200  # EDGE_S = 0.2 s before the end
    assert (settled.stop - 1 - settled.start) % 1000 == 0  # whole 1 s cycles
    gappy = prepare(_run(drop=slice(10_005, 10_012)), 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN,
                    channels=("speed_rad_s",), start=Start.SETTLED)
    with pytest.raises(ValueError, match="clean stretch"):
        comparison_window(gappy)


def test_the_clean_stretch_is_the_longest_without_gaps_or_nan():
    run = _run(drop=slice(5_000, 5_010))
    run.channels["speed_rad_s"][20_000] = np.nan
    clean = run.clean_stretch(("speed_rad_s",))
    assert clean.time_s[0] == pytest.approx(2.0 + 5_010 / RATE_HZ)
    assert clean.time_s.size == 15_000 and np.all(np.isfinite(clean.channels["speed_rad_s"]))


@pytest.mark.parametrize("kind, duration_s, reason", [
    ("offline_generator", 3.0, "kind offline_generator is not predicted here"),
    ("sine", 1.2, "shorter than one whole cycle"),
])
def test_a_run_the_report_cannot_compare_is_unusable_with_the_reason(tmp_path, kind, duration_s, reason):
    run = _run(duration_s)
    path = write_run(tmp_path / "r.h5", run.time_s, run.channels, {"frequency_hz": 1.0, "amplitude_m": 0.025,
                     "load_ohm": 20.0, "accumulator_l": 0.16}, kind=kind, sample_rate_hz=RATE_HZ, run_id="r")
    result = compare_run(RunFile(path), load_parameters())
    assert isinstance(result, Unusable) and result.run_id == "r" and reason in result.reason, result


def test_a_run_settled_from_rest_in_motion_is_led_in_without_the_filters_edge():
    run = _run()  # starts at 20 rad/s: in motion
    settled = prepare(run, 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",),
                      start=Start.SETTLED)
    measured = prepare(run, 1000.0, edge_s=0.0, decimation=Decimation.BLOCK_MEAN, channels=("speed_rad_s",))
    assert measured.lead_in == () and settled.lead_in[0].size == max(PHASES) * 1000
    v_true = 2 * np.pi * 0.025 * np.cos(2 * np.pi * settled.start_s)
    assert abs(settled.drive[1][0] - v_true) < 1e-7 < abs(measured.drive[1][0] - v_true)  # no edge at the seam
    step = np.max(np.abs(np.diff(settled.drive[0])))
    assert abs(settled.lead_in[0][-1] - settled.drive[0][0]) <= step * 1.01  # the phase runs on
    at_rest = MeasuredRun("r", "sine", run.time_s, {**run.channels, "speed_rad_s": np.zeros(run.time_s.size)},
                          RATE_HZ, 20.0, 0.16, 1.0, 0.025)
    assert prepare(at_rest, 1000.0, edge_s=0.0, start=Start.SETTLED).lead_in == ()
