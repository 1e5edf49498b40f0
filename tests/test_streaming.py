"""A run streamed block by block (model/streaming.py, `regen simulate`): its channels and
integrator counts simulate()'s bit for bit, its summary and energy audit simulate()'s to
round-off and those of the same channels held in memory, its run file readable and
exported, its memory bounded whatever its duration."""

from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
import pytest

from campaign.execution.simulated_run import RunFileStream
from daq.interchange import export_runs, import_runs
from daq.runfile import RunFile
from model import Experiment, RoadProfile, Sine, Solution, load_parameters, simulate
from model.solver import conditions_of, simulator_for
from model.streaming import simulate_streamed
from model.system import N_STATES
from tests.cli import run_regen


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def streamed(params, experiment, rate_hz, block_samples):
    """The streamed run and the blocks it handed over, joined: the same run in memory."""
    blocks = []
    run = simulate_streamed(params, experiment, lambda ch: blocks.append({k: v.copy() for k, v in ch.items()}),
                            rate_hz, block_samples=block_samples)
    channels = {name: np.concatenate([b[name] for b in blocks]) for name in blocks[0]}
    t = np.arange(run.n_samples, dtype=float) / rate_hz
    reference = simulate(params, experiment, rate_hz)  # the run in one block
    in_memory = Solution(time_s=t, channels=channels, conditions=run.conditions, constants=reference.constants,
                         j_t=reference.j_t, l_in=reference.l_in, period_s=experiment.period_s)
    return run, in_memory, reference


def numbers(summary: dict, prefix: str = "") -> dict[str, float]:
    """Every number of a summary, its nested tables' by dotted name."""
    out = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out.update(numbers(value, f"{prefix}{key}."))
        elif isinstance(value, float | int):
            out[prefix + key] = float(value)
    return out


def assert_same_summary(streamed_summary: dict, in_memory_summary: dict, rel: float, audit: float) -> None:
    """The same numbers to rel of each; each energy of the audit and its residual (a
    difference of works some 1e4 times its size) also to `audit` of the input work.

    Against the same channels held in memory, `audit` absorbs what the channels lose: from
    them (Solution.summary without sums) the chambers' ln P is ln(p_gauge + p_atm), which
    loses a refilling chamber's low pressures (1e-6 of the chambers' energy on a class C
    road; NaN, once it rounds to 0 at 10 kHz) where the streamed sums take the ln P state
    itself (model/window_sums.py)."""
    a, b = numbers(streamed_summary), numbers(in_memory_summary)
    assert a.keys() == b.keys()
    input_j = abs(b["energy_audit.input_j"])
    for key in b:
        in_audit = key.startswith("energy_audit.") or key == "energy_balance_error"
        if math.isnan(b[key]):
            assert in_audit, key
            continue
        tolerance = rel * abs(b[key])
        if in_audit:
            tolerance = max(tolerance, audit * (1.0 if key.endswith("balance_error") else input_j))
        assert a[key] == pytest.approx(b[key], rel=0, abs=tolerance + 1e-300), key


def assert_one_block_run(run, in_memory: Solution, one_block: Solution) -> None:
    """The streamed run is simulate()'s: the same steps (the integrator's counts), so the
    same channels bit for bit, and the summary to the order of the sums' additions (1e-12
    of each number; the audit's, 1e-12 of the input work)."""
    assert run.stats == one_block.stats
    assert in_memory.channels.keys() == one_block.channels.keys()
    for name, series in one_block.channels.items():
        np.testing.assert_array_equal(in_memory.channels[name], series, err_msg=name)
    assert_same_summary(run.summary, one_block.summary(), 1e-12, 1e-12)
    assert run.summary["window_s"] == one_block.summary()["window_s"]


def road_run(params, duration_s, rate_hz, block_samples):
    return streamed(params, Experiment("road", RoadProfile("C", 20.0, seed=4), 20.0, 0.32, duration_s), rate_hz,
                    block_samples)


def test_road_summary_is_the_in_memory_summary(params):
    run, in_memory, one_block = road_run(params, 3.0, 2000.0, 1500)
    assert run.n_samples == 6001 and in_memory.time_s.size == 6001  # each sample handed over once
    assert_same_summary(run.summary, in_memory.summary(), 1e-10, 1e-8)
    assert_one_block_run(run, in_memory, one_block)


def test_parts_shorter_than_a_step_are_the_one_block_run(params):
    """At 1 MHz a 2 ms step spans 2000 samples, more than a part's 512 (block_samples 1,
    rounded up to ROTATED_SAMPLES): parts that end inside one step, with no sample of
    their own, and inputs kept across them beyond a part's buffer."""
    run, in_memory, one_block = streamed(params, Experiment("sine", Sine(1.0, 0.001), 20.0, 0.32, 0.05), 1e6, 1)
    assert one_block.stats["steps"] < run.n_samples / 512  # the steps longer than the parts: the case exercised
    assert_one_block_run(run, in_memory, one_block)


def test_sine_cycles_are_the_in_memory_cycles(params):
    run, in_memory, one_block = streamed(params, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 4.5), 2000.0, 1500)
    assert len(run.cycles) == 4
    for ours, theirs in zip(run.cycles, in_memory.cycles(), strict=True):
        for key, value in theirs.items():
            assert ours[key] == pytest.approx(value, rel=1e-12, abs=1e-300), key
    assert_same_summary(run.summary, in_memory.summary(), 1e-10, 1e-8)
    assert_one_block_run(run, in_memory, one_block)


def test_a_part_that_does_not_continue_the_run_is_refused(params):
    sim = simulator_for(params, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 1.0), 1000.0, 1e-4, (0.0, 0.0, 0.0))
    x = np.zeros(600)
    with pytest.raises(ValueError, match="starts with its sample 0"):
        sim.run_part(x, x, x, 5, 1001)
    first, states = sim.run_part(x, x, x, 0, 1001)
    assert first == 0 and states.shape[0] == N_STATES
    with pytest.raises(ValueError, match="do not continue a run of 1001 samples"):
        sim.run_part(x, x, x, 700, 1001)  # a gap after the samples given
    with pytest.raises(RuntimeError, match="within a run in parts"):
        sim.set_load_ohm(10.0)


def peak_traced_bytes(params, duration_s):
    exp = Experiment("sine", Sine(2.0, 0.02), 20.0, 0.32, duration_s)
    simulate_streamed(params, exp, lambda ch: None, 2000.0, block_samples=2000)  # loaded, compiled
    tracemalloc.start()
    try:
        simulate_streamed(params, exp, lambda ch: None, 2000.0, block_samples=2000)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_is_that_of_a_block_whatever_the_duration(params):
    """The peak of what is allocated (numpy's buffers included) is the same for a run 4x
    as long, and less than a tenth of what the longer run's channels would take held. A
    part's channels are computed beside the next part's steps, so the peak is that of one
    to two parts, as the two threads happen to overlap (measured: within 8 % of each other)."""
    short, long = peak_traced_bytes(params, 8.0), peak_traced_bytes(params, 32.0)
    assert long < 1.25 * short
    held = 41 * 8 * int(32.0 * 2000.0)  # every channel, displacement and velocity of the long run
    assert long < held / 10


def test_streamed_file_reads_and_round_trips_through_export(params, tmp_path):
    exp = Experiment("road", RoadProfile("B", 20.0, seed=1), 20.0, 0.32, 1.0)
    blocks = []
    with RunFileStream(tmp_path / "road.h5", params, conditions_of(exp), 2000.0) as stream:
        simulate_streamed(params, exp, lambda ch: (stream(ch), blocks.append({k: v.copy() for k, v in ch.items()})),
                          2000.0, block_samples=700)
    run = RunFile(tmp_path / "road.h5")
    assert run.state == "complete" and run.n_samples == 2001 and run.kind == "road"
    np.testing.assert_array_equal(run.time_s(), np.arange(2001) / 2000.0)
    assert run.conditions["road_class"] == "B" and "j_t_kg_m2" in run.parameters_toml
    for name in run.channel_names:
        np.testing.assert_array_equal(run.channel(name), np.concatenate([b[name] for b in blocks]))
    assert run.frame().shape == (2001, len(run.channel_names))
    export_runs(tmp_path / "road.h5", tmp_path / "exported", "csv")
    [path] = import_runs(tmp_path / "exported", tmp_path / "imported").paths
    back = RunFile(path)
    assert back.channel_names == run.channel_names and back.n_samples == run.n_samples
    for name in run.channel_names:
        np.testing.assert_array_equal(back.channel(name), run.channel(name))


def test_a_failed_run_leaves_no_file(params, tmp_path):
    exp = Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 2.0)

    def fail_at_the_second_block(channels, seen=[]):  # noqa: B006  (the blocks seen so far)
        seen.append(1)
        if len(seen) == 2:
            raise RuntimeError("disk went away")

    with pytest.raises(RuntimeError), RunFileStream(tmp_path / "r.h5", params, conditions_of(exp), 1000.0) as stream:
        simulate_streamed(params, exp, lambda ch: (stream(ch), fail_at_the_second_block(ch)), 1000.0,
                          block_samples=500)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_60_s_road_run_streams_the_in_memory_summary(params):
    """The issue's case: 60 s of class C road at 10 kHz, its summary and audit from the
    streamed sums against the same channels held in memory and against the run
    integrated in one block (its channels bit for bit), both to round-off."""
    run, in_memory, one_block = road_run(params, 60.0, 10_000.0, 16_384)
    assert_same_summary(run.summary, in_memory.summary(), 1e-10, 1e-8)
    assert_one_block_run(run, in_memory, one_block)


@pytest.mark.slow
def test_cli_streams_a_road_run_into_a_file_that_exports(tmp_path):
    out = tmp_path / "road.h5"
    proc = run_regen("simulate", "--kind", "road", "--duration-s", "2", "--out", out, "--json", tmp_path / "s.json")
    assert proc.returncode == 0, proc.stderr
    run = RunFile(out)
    assert run.state == "complete" and run.n_samples == 20_001  # two blocks
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["window_s"] == [1.0, 2.0] and summary["cycles"] == []
    proc = run_regen("export", out, "--format", "mf4", "--out", tmp_path / "exported")
    assert proc.returncode == 0, proc.stderr
    [path] = import_runs(tmp_path / "exported", tmp_path / "imported").paths
    np.testing.assert_array_equal(RunFile(path).channel("p_motor_pa"), run.channel("p_motor_pa"))
