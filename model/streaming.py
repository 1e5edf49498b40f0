"""A run simulated block by block, in memory bounded whatever its duration.

simulate() (model/solver.py) integrates a run in one block and keeps every channel of
it, about 3.8 MB per simulated second at 10 kHz: an hour of road would need 14 GB.
simulate_streamed advances the same Simulator over the run in parts (Simulator.run_part):
it samples the excitation about BLOCK_SAMPLES samples ahead at a time, hands each part's
channels to the caller (`regen simulate --out` writes them to the run file as they come)
and keeps of them only what the summary needs: the window's sums (model/window_sums.py,
taken in the channel pass as simulate()'s are), each whole cycle's integrals and peaks,
and the four channels' samples at the window's ends that the audit's stored energies need.

The parts take simulate()'s steps: the integrator keeps the step in progress at the end
of the inputs given (it needs the input at the step's end) for the next part, its samples
the next part's, so that each part's samples are those the steps passed. The
excitation is sampled in pieces that start at multiples of ROTATED_SAMPLES, where
RoadProfile.sample restarts its phasors (model/excitation.py) for the times given in one
piece, so that a road's input is the one-block run's, bit for bit. So the channels are
simulate()'s bit for bit, and the summary is its summary to the order of the sums'
additions (round-off: tests/test_streaming.py).

A part's channels (the channel pass, its sums, its cycles and the caller's consume) are
computed on a thread of their own while the next part is integrated: the compiled kernels
release the GIL, so on two cores a run takes about the longer of the two instead of their
sum (60 s of a 1 Hz sine at 10 kHz, in one process: 0.097 s against 0.150 s one after the
other, CPU 0.170 s against 0.150 s). The parts are passed in order, one at a time, so the
results are those of the parts taken one after the other, bit for bit, and at most two
parts are held.

Each part starts with the last sample of the part before (the simulator's latest, its
channels computed again), so each trapezoid interval lies in one part and the parts'
sums add up to the run's; the caller gets each sample once. The excitation's buffer is
reused from piece to piece (_Inputs: it keeps the inputs a step in progress still needs).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from model.excitation import ROTATED_SAMPLES, Excitation
from model.experiment import Experiment
from model.parameters import ParameterSet
from model.simulator import DEFAULT_RTOL, Simulator
from model.solution import (
    axis_rate_hz,
    cycle_slices,
    from_integrals,
    metrics_from_sums,
    window_of,
)
from model.solver import DEFAULT_SAMPLE_RATE_HZ, conditions_of, simulator_for, stats_of
from model.system import Constants
from model.window_sums import WindowSums, cycle_integrals, cycle_sums, empty_cycle_values, empty_values

BLOCK_SAMPLES = 16_384
"""Samples of excitation sampled ahead per part (1.6 s at 10 kHz; rounded up to a whole
number of ROTATED_SAMPLES): the part's states and 39 channels, 6 MB, which the allocator
reuses from part to part; per part, a few ms of Python around them."""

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
    """simulate(), its samples handed to consume part by part instead of kept: every
    channel of Solution.channels over the part's samples, each sample once and in order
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
    inputs = _Inputs(experiment.excitation, sample_rate_hz, block_samples, n)
    sim = simulator_for(params, experiment, sample_rate_hz, rtol, inputs.at(0))
    channel_pass = _ChannelPass(sim, sample_rate_hz, window.start, n, values, cycles, consume)
    with ThreadPoolExecutor(max_workers=1) as beside:  # a part's channels beside the next part's steps
        passed: Future[None] | None = None
        while True:
            first, states = sim.run_part(inputs.xs, inputs.vs, inputs.accs, inputs.first, n)
            end = first + states.shape[1]  # the part's samples: first (the latest before) to end - 1
            if passed is not None:
                passed.result()  # the part before's channels done: at most two parts in memory
                passed = None
            if end - first > 1:
                x, v = (np.array(a) for a in inputs.between(first, end))  # the buffers are sampled on meanwhile
                passed = beside.submit(channel_pass, first, states, x, v)
            if end == n:
                break
            inputs.extend(keep_from=max(end - 2, 0))  # from the sample before the latest (Simulator.run_part)
        if passed is not None:
            passed.result()
    sums, ends = channel_pass.sums, channel_pass.ends
    assert sums is not None  # the last part ends the run, in the window
    ch = {name: np.array([ends[window.start][name], ends[n - 1][name]]) for name in ENDS}
    summary = metrics_from_sums(sums, ch, sim.constants, params["j_t_kg_m2"], params["l_in_h"],
                                (n - 1) / sample_rate_hz - window.start / sample_rate_hz)
    summary["energy_balance_error"] = summary["energy_audit"]["energy_balance_error"]
    summary["window_s"] = [window.start / sample_rate_hz, (n - 1) / sample_rate_hz]
    return StreamedRun(conditions_of(experiment), n, sample_rate_hz, stats_of(sim), summary, cycles.summaries())


class _ChannelPass:
    """A part's channels, in the order of the parts, on a thread of its own beside the
    integration of the next part (the compiled kernels release the GIL): the part's
    channels and the window's sums (Simulator.part_block), its cycles' sums, the window's
    end samples, and the caller's consume."""

    def __init__(self, sim: Simulator, sample_rate_hz: float, window_start: int, n: int, values: np.ndarray,
                 cycles: _Cycles, consume: Callable[[dict[str, np.ndarray]], None]) -> None:
        self._sim = sim
        self._sample_rate_hz = sample_rate_hz
        self._window_start = window_start
        self._n = n
        self._values = values
        self._cycles = cycles
        self._consume = consume
        self.sums: WindowSums | None = None
        self.ends: dict[int, dict[str, float]] = {}

    def __call__(self, first: int, states: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
        end = first + states.shape[1]
        t = np.arange(first, end, dtype=float)
        t /= self._sample_rate_hz  # the times simulate() gives these samples, bit for bit
        start = self._window_start
        self.sums = WindowSums(t, max(0, start - first), self._values) if end > start else None
        block = self._sim.part_block(first, states, x, v, self.sums)
        channels = block.channels
        self._cycles.add(first, t, block.derived, v, self._sim.constants)
        for k in (start, self._n - 1):
            if first <= k < end:
                self.ends[k] = {name: float(channels[name][k - first]) for name in ENDS}
        self._consume(channels if first == 0 else {name: series[1:] for name, series in channels.items()})


class _Inputs:
    """The excitation at the run's samples first..end - 1, sampled ahead of the integration
    in pieces of about block_samples that start at multiples of ROTATED_SAMPLES (the one-block
    run's input, bit for bit: the module's docstring), in buffers reused from piece to piece."""

    def __init__(self, excitation: Excitation, sample_rate_hz: float, block_samples: int, n_samples: int) -> None:
        self._excitation = excitation
        self._sample_rate_hz = sample_rate_hz
        self._piece = -(-block_samples // ROTATED_SAMPLES) * ROTATED_SAMPLES
        self._n_samples = n_samples
        self._buffers = np.empty((3, self._piece + ROTATED_SAMPLES))
        self.first = self.end = 0
        self.extend(keep_from=0)

    @property
    def xs(self) -> np.ndarray:
        return self._buffers[0, :self.end - self.first]

    @property
    def vs(self) -> np.ndarray:
        return self._buffers[1, :self.end - self.first]

    @property
    def accs(self) -> np.ndarray:
        return self._buffers[2, :self.end - self.first]

    def at(self, k: int) -> tuple[float, float, float]:
        """Displacement, velocity and acceleration at the run's sample k."""
        x, v, a = self._buffers[:, k - self.first]
        return float(x), float(v), float(a)

    def between(self, first: int, end: int) -> tuple[np.ndarray, np.ndarray]:
        """The displacements and velocities at the run's samples first..end - 1."""
        return self._buffers[0, first - self.first:end - self.first], self._buffers[1, first - self.first:end - self.first]

    def extend(self, keep_from: int) -> None:
        """The next piece sampled, the samples before keep_from dropped."""
        end = min(self.end + self._piece, self._n_samples)
        kept, new = self.end - keep_from, end - self.end
        if kept + new > self._buffers.shape[1]:  # a part shorter than its step: the inputs kept outgrow the buffer
            self._buffers = np.concatenate((self._buffers, np.empty((3, kept + new - self._buffers.shape[1]))), axis=1)
        self._buffers[:, :kept] = self._buffers[:, keep_from - self.first:self.end - self.first]
        t = np.arange(self.end, end, dtype=float)
        t /= self._sample_rate_hz  # the times simulate() gives these samples, bit for bit
        self._buffers[:, kept:kept + new] = self._excitation.sample(t)
        self.first, self.end = keep_from, end


class _Cycles:
    """Each whole cycle's integrals and peaks, added block by block: what Solution.cycles()
    computes from the whole run's channels (a cycle's means from the integrals of MEANS
    and SWEPT over it: window_sums.cycle_sums of its part in each block, added)."""

    def __init__(self, slices: list[slice], sample_rate_hz: float) -> None:
        self._slices = slices
        self._sample_rate_hz = sample_rate_hz
        self._values = [empty_cycle_values() for _ in slices]
        self._open = 0
        """The first cycle not yet ended by the blocks so far."""

    def add(self, first: int, t: np.ndarray, derived: np.ndarray, velocity_m_s: np.ndarray, c: Constants) -> None:
        """The parts of the cycles in a block of samples first.. at times t, its channels
        derived (N_CHANNELS, n) and its velocities."""
        k = self._open
        while k < len(self._slices) and self._slices[k].start < first + t.size:
            cycle = self._slices[k]
            cycle_sums(derived, velocity_m_s, c, t, max(cycle.start, first) - first,
                       min(cycle.stop, first + t.size) - first, self._values[k])
            if cycle.stop <= first + t.size:
                self._open = k + 1
            k += 1

    def summaries(self) -> list[dict]:
        """Solution.cycles(): each cycle's means and peaks, its duration that of simulate()'s time axis."""
        rate = self._sample_rate_hz
        return [dict(cycle=k + 1, **from_integrals(*cycle_integrals(values), (sl.stop - 1) / rate - sl.start / rate))
                for k, (sl, values) in enumerate(zip(self._slices, self._values))]
