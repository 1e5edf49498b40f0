"""A run simulated block by block, in memory bounded whatever its duration.

simulate() (model/solver.py) integrates a run in one block and keeps every channel of
it, about 3.8 MB per simulated second at 10 kHz: an hour of road would need 14 GB.
simulate_streamed advances the same Simulator over BLOCK_SAMPLES samples at a time: it
samples the excitation for each block's times alone, hands the block's channels to the
caller (`regen simulate --out` writes them to the run file as they come) and keeps of
them only what the summary needs: the window's sums (model/window_sums.py, taken in the
channel pass as simulate()'s are), each whole cycle's integrals and peaks, and the four
channels' samples at the window's ends that the audit's stored energies need.

Each block starts with the last sample of the block before (the simulator's present
sample, given its own input again), so each trapezoid interval lies in one block and the
blocks' sums add up to the run's; the caller gets each sample once. The summary is that
of the same channels held in memory (Solution.summary) to round-off. The channels are
not simulate()'s to round-off: the integrator ends a step at the end of each block
(model/rosenbrock.py integrates over a block and no further), a step sequence other than
the one-block run's, so they differ from its by the integrator's tolerance (rtol 1e-4;
about 1e-5 of a channel's scale, 1e-6 of the summary's means, tests/test_streaming.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from model import energy
from model.experiment import Experiment
from model.parameters import ParameterSet
from model.simulator import DEFAULT_RTOL
from model.solution import (
    axis_rate_hz,
    cycle_slices,
    from_integrals,
    metrics_from_sums,
    swept_flow,
    window_of,
)
from model.solver import DEFAULT_SAMPLE_RATE_HZ, conditions_of, simulator_for, stats_of
from model.system import Constants
from model.window_sums import MAXIMA, MEANS, MINIMA, SWEPT, WindowSums, empty_values

BLOCK_SAMPLES = 16_384
"""Samples per block (1.6 s at 10 kHz): the block's states and 39 channels, 6 MB, reused
from block to block by the allocator; per block, a few ms of Python around them."""

ENDS = ("speed_rad_s", "current_a", "p_gas_pa", "p_acc_pa")
"""The channels whose values at the window's first and last samples the audit's stored
energies take (energy.stored_energy_change)."""


@dataclass
class StreamedRun:
    """What is kept of a streamed run: its conditions, the integrator's counts, and the
    summary and per-cycle summaries Solution.summary() and Solution.cycles() give."""

    conditions: dict
    n_samples: int
    sample_rate_hz: float
    stats: dict[str, int]
    summary: dict = field(repr=False)
    cycles: list[dict] = field(repr=False)


def simulate_streamed(params: ParameterSet, experiment: Experiment, consume: Callable[[dict[str, np.ndarray]], None],
                      sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ, rtol: float = DEFAULT_RTOL,
                      block_samples: int = BLOCK_SAMPLES) -> StreamedRun:
    """simulate(), its samples handed to consume block by block instead of kept: every
    channel of Solution.channels over the block's samples, each sample once and in order
    (the arrays are valid during the call only)."""
    if block_samples < 1:
        raise ValueError(f"block_samples must be >= 1, got {block_samples}")
    n = int(round(experiment.duration_s * sample_rate_hz)) + 1
    if n < 2:
        raise ValueError(f"duration_s {experiment.duration_s:g} is under one sample at {sample_rate_hz:g} Hz")
    rate = axis_rate_hz(n, sample_rate_hz)
    window = window_of(n, rate, experiment.period_s)
    cycles = _Cycles(cycle_slices(n, rate, experiment.period_s), sample_rate_hz)
    values = empty_values()
    ends: dict[int, dict[str, float]] = {}
    sim = sums = None
    first = 0  # the block's first sample: the last of the block before (0 for the first block)
    carried: tuple[np.ndarray, ...] = ()
    while first < n - 1:
        end = min(first + block_samples, n - 1) + 1
        t = np.arange(first, end, dtype=float)
        t /= sample_rate_hz  # the times simulate() gives these samples, bit for bit
        new = experiment.excitation.sample(t[1:] if carried else t)
        x, v, a = (np.concatenate(pair) for pair in zip(carried, new)) if carried else new
        if sim is None:
            sim = simulator_for(params, experiment, sample_rate_hz, rtol, (float(x[0]), float(v[0]), float(a[0])))
        sums = WindowSums(t, max(0, window.start - first), values) if end > window.start else None
        channels = sim.run_from_present(x, v, a, sums).channels
        cycles.add(first, t, channels, sim.constants)
        for k in (window.start, n - 1):
            if first <= k < end:
                ends[k] = {name: float(channels[name][k - first]) for name in ENDS}
        consume(channels if first == 0 else {name: series[1:] for name, series in channels.items()})
        carried = (x[-1:], v[-1:], a[-1:])
        first = end - 1
    assert sim is not None and sums is not None  # n >= 2: one block at least, the last in the window
    ch = {name: np.array([ends[window.start][name], ends[n - 1][name]]) for name in ENDS}
    summary = metrics_from_sums(sums, ch, sim.constants, params["j_t_kg_m2"], params["l_in_h"],
                                (n - 1) / sample_rate_hz - window.start / sample_rate_hz)
    summary["energy_balance_error"] = summary["energy_audit"]["energy_balance_error"]
    summary["window_s"] = [window.start / sample_rate_hz, (n - 1) / sample_rate_hz]
    return StreamedRun(conditions_of(experiment), n, sample_rate_hz, stats_of(sim), summary, cycles.summaries())


class _Cycles:
    """Each whole cycle's integrals and peaks, added block by block: what Solution.cycles()
    computes from the whole run's channels (a cycle's means from the integrals of MEANS
    and SWEPT over it: energy.integrals of its part in each block, added)."""

    def __init__(self, slices: list[slice], sample_rate_hz: float) -> None:
        self._slices = slices
        self._sample_rate_hz = sample_rate_hz
        self._works = [dict.fromkeys((*MEANS, SWEPT), 0.0) for _ in slices]
        self._maxima = [dict.fromkeys(MAXIMA, -np.inf) for _ in slices]
        self._minima = [dict.fromkeys(MINIMA, np.inf) for _ in slices]
        self._open = 0
        """The first cycle not yet ended by the blocks so far."""

    def add(self, first: int, t: np.ndarray, ch: dict[str, np.ndarray], c: Constants) -> None:
        """The parts of the cycles in a block of samples first.. at times t."""
        k = self._open
        while k < len(self._slices) and self._slices[k].start < first + t.size:
            cycle = self._slices[k]
            part = slice(max(cycle.start, first) - first, min(cycle.stop, first + t.size) - first)
            series = {name: ch[name][part] for name in MEANS}
            series[SWEPT] = swept_flow(ch["velocity_m_s"][part], c)
            for name, w in energy.integrals(series, t[part]).items():
                self._works[k][name] += w
            for name in MAXIMA:
                self._maxima[k][name] = float(np.maximum(self._maxima[k][name], ch[name][part].max()))
            for name in MINIMA:
                self._minima[k][name] = float(np.minimum(self._minima[k][name], ch[name][part].min()))
            if cycle.stop <= first + t.size:
                self._open = k + 1
            k += 1

    def summaries(self) -> list[dict]:
        """Solution.cycles(): each cycle's means and peaks, its duration that of simulate()'s time axis."""
        rate = self._sample_rate_hz
        return [dict(cycle=k + 1, **from_integrals(w, mx, mn, (sl.stop - 1) / rate - sl.start / rate))
                for k, (sl, w, mx, mn) in enumerate(zip(self._slices, self._works, self._maxima, self._minima))]
