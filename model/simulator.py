"""The model stepped block by block, as the simulated rig runs it.

The same integrator and right-hand side as `simulate`; the caller supplies the piston's
displacement, velocity and acceleration for each new sample (the simulated actuator's
trajectory), and can switch the load or the drive between blocks.

A block of the rig ends its last step at its last sample (advance: the next block's input
is not known yet). A run whose length is known (run_part, model/streaming.py) instead
keeps the step in progress across its parts, so that it takes the steps of the whole run
in one block (run_from_present, simulate()) and gives the same states bit for bit.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from model.derived import DERIVED_NAMES
from model.derived_kernel import N_CHANNELS, derive_block
from model.parameters import ParameterSet
from model.rosenbrock import N_STATS, advance_steps, integrate, start_step
from model.system import (
    MODE_OFFLINE,
    N_STATES,
    STATE_NAMES,
    STATE_NOMINALS,
    Y_CURRENT,
    Y_OMEGA,
    Constants,
    build_constants,
    initial_state,
)
from model.window_sums import WindowSums

DEFAULT_RTOL = 1e-4
DEFAULT_MAX_STEP_S = 2e-3


class Block:
    """Consecutive output samples: time and every channel (measured names + internals),
    derived from the states after the integration (model/derived_kernel.py's derive_block)."""

    def __init__(self, time0_s: float, dt: float, first: int, displacement_m: np.ndarray, velocity_m_s: np.ndarray,
                 derived: np.ndarray) -> None:
        self._time0_s = time0_s
        self._dt = dt
        self._first = first
        self.derived = derived
        """The derived channels as one array, (N_CHANNELS, n), rows in DERIVED_NAMES' order."""
        self.channels: dict[str, np.ndarray] = dict(zip(DERIVED_NAMES, derived))
        """Every derived channel (model/derived.py), displacement_m and velocity_m_s."""
        self.channels["displacement_m"] = displacement_m
        self.channels["velocity_m_s"] = velocity_m_s

    @cached_property
    def time_s(self) -> np.ndarray:
        """The samples' times, time0_s + k dt for k = first.. (computed when first asked
        for: simulate() has its own time axis)."""
        return self._time0_s + self._dt * np.arange(self._first, self._first + len(self))

    def __len__(self) -> int:
        return self.channels["displacement_m"].size


class Simulator:
    """The rig model advanced in time by the caller, sample block by sample block."""

    def __init__(self, params: ParameterSet, accumulator_l: float, sample_rate_hz: float = 10_000.0,
                 *, initial_displacement_m: float = 0.0, initial_velocity_m_s: float = 0.0,
                 initial_acceleration_m_s2: float = 0.0, rtol: float = DEFAULT_RTOL,
                 max_step_s: float = DEFAULT_MAX_STEP_S) -> None:
        if not sample_rate_hz > 0:
            raise ValueError(f"sample_rate_hz must be > 0, got {sample_rate_hz}")
        self.params = params
        self.accumulator_l = accumulator_l
        self.dt = 1.0 / sample_rate_hz
        self.rtol = rtol
        self.max_step_s = max_step_s
        self.load_ohm: float | None = None
        self.drive_speed_rad_s: float | None = None
        self._constants = build_constants(params, accumulator_l, None)
        self.y = initial_state(self._constants)
        self.time_s = 0.0
        self._last_input = (float(initial_displacement_m), float(initial_velocity_m_s), float(initial_acceleration_m_s2))
        self._h = 1e-6
        self.stats = np.zeros(N_STATS, dtype=np.int64)
        """Right-hand-side evaluations, Jacobian evaluations, steps, rejected steps."""
        self._run: _RunInProgress | None = None
        self._parts_origin_s = 0.0
        """The time of the latest run in parts' sample 0."""

    def warm_up(self) -> None:
        """Compile the numerics now (or load them from numba's on-disk cache), on a
        throw-away copy, so the first real block is not kept waiting ~15 s on a fresh checkout."""
        probe = Simulator(self.params, self.accumulator_l, 1.0 / self.dt)
        probe.set_load_ohm(1.0)
        probe.advance(np.zeros(2), np.zeros(2), np.zeros(2))

    def set_load_ohm(self, load_ohm: float | None) -> None:
        """Connect the load bank at load_ohm, or open the circuit (None): current stops."""
        if load_ohm is not None and not load_ohm > 0:
            raise ValueError(f"load_ohm must be > 0 or None, got {load_ohm}")
        self.load_ohm = load_ohm
        if load_ohm is None:
            self.y[Y_CURRENT] = 0.0
        self._rebuild()

    def set_drive_speed_rad_s(self, speed: float | None) -> None:
        """Offline set-up: the drive imposes the shaft speed (None: the motor drives it)."""
        self.drive_speed_rad_s = speed
        if speed is not None:
            self.y[Y_OMEGA] = speed
        self._rebuild()

    def _rebuild(self) -> None:
        if self._run is not None:
            raise RuntimeError("the load or the drive changed within a run in parts (Simulator.run_part)")
        self._constants = build_constants(self.params, self.accumulator_l, self.load_ohm, self.drive_speed_rad_s)
        self._h = 1e-6

    @property
    def constants(self) -> Constants:
        """The compiled model's constants for the present configuration."""
        return self._constants

    @property
    def offline(self) -> bool:
        return self._constants.mode == MODE_OFFLINE

    def advance(self, displacement_m: np.ndarray, velocity_m_s: np.ndarray,
                acceleration_m_s2: np.ndarray) -> Block:
        """Integrate over len(displacement_m) samples; input k is at time_s + (k+1) dt."""
        x0, v0, a0 = self._last_input
        return self._block(np.concatenate(([x0], np.asarray(displacement_m, dtype=float))),
                           np.concatenate(([v0], np.asarray(velocity_m_s, dtype=float))),
                           np.concatenate(([a0], np.asarray(acceleration_m_s2, dtype=float))), first=1)

    def run_from_present(self, displacement_m: np.ndarray, velocity_m_s: np.ndarray,
                         acceleration_m_s2: np.ndarray, sums: WindowSums | None = None) -> Block:
        """advance() over the inputs after the first, the block starting with the present
        sample: input k is at time_s + k dt, input 0 the present one (taken as given, in
        place of the last block's or the constructor's). A whole run in one block, without
        a copy of its excitation: the block's displacement_m and velocity_m_s are the
        arrays given, when float64 and contiguous. sums, if given, receives the summary's
        sums over its window of the block's samples, taken with the channels."""
        return self._block(np.ascontiguousarray(displacement_m, dtype=float),
                           np.ascontiguousarray(velocity_m_s, dtype=float),
                           np.ascontiguousarray(acceleration_m_s2, dtype=float), first=0, sums=sums)

    def run_with_sensitivities(self, displacement_m: np.ndarray, velocity_m_s: np.ndarray,
                               acceleration_m_s2: np.ndarray, dc_dp: np.ndarray,
                               s0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """run_from_present's integration with the forward sensitivities of P parameters
        (model/rosenbrock.py): dc_dp (N_SENSITIVE, P), the constants' slopes in them
        (model/sensitivity.py), and s0 (N_STATES, P), the present state's. Returns the
        states (N_STATES, n) and their slopes (P, N_STATES, n) at every sample, the present
        one first; the channels are the caller's to derive (model/sensitivity.py)."""
        xs, vs, accs = (np.ascontiguousarray(a, dtype=float) for a in (displacement_m, velocity_m_s, acceleration_m_s2))
        n = len(xs) - 1
        states = np.empty((N_STATES, n + 1))
        states[:, 0] = self.y
        s = np.array(s0, dtype=float)
        slopes = np.empty((s.shape[1], N_STATES, n + 1))
        slopes[:, :, 0] = s.T
        self._h = integrate(self.y, self.time_s, self.dt, xs, vs, accs, self._constants, self.rtol, self._h,
                            self.max_step_s, STATE_NOMINALS, states, self.stats, np.ascontiguousarray(dc_dp), s, slopes)
        self.time_s = float(self.time_s + n * self.dt)
        self._last_input = (float(xs[-1]), float(vs[-1]), float(accs[-1]))
        return states, slopes

    def run_part(self, displacement_m: np.ndarray, velocity_m_s: np.ndarray, acceleration_m_s2: np.ndarray,
                 first_input: int, n_samples: int) -> tuple[int, np.ndarray]:
        """Part of a run of n_samples from the present sample (the run's sample 0), as far
        as the inputs given reach: input k is the run's sample first_input + k, at time_s +
        (first_input + k) dt, the first at or before the sample before the latest one
        returned (0 to start), the last one after it. The step in progress at the inputs'
        end is kept for the next part (model/rosenbrock.py's advance_steps), so that the
        parts take the steps of run_from_present over the whole run and give its states bit
        for bit; the part with the run's last input ends the run (the present sample then
        its last, as after run_from_present). Returns the latest sample returned before
        (0 to start) and the states (N_STATES, m), channel-major: that sample's first,
        then those of the m - 1 samples the steps passed."""
        xs, vs, accs = (np.ascontiguousarray(a, dtype=float) for a in (displacement_m, velocity_m_s, acceleration_m_s2))
        run = self._run
        if run is None:
            if first_input != 0:
                raise ValueError(f"a run in parts starts with its sample 0, not {first_input}")
            run = self._run = _RunInProgress(self.time_s, n_samples, self.y)
            self._parts_origin_s = self.time_s
            start_step(self.y, run.t_s, run.origin_s, self.dt, 0, xs, vs, accs, self._constants, run.f, run.ft,
                       run.jac, self.stats)
        last_input = first_input + len(xs) - 1
        continues = first_input <= max(run.sample - 1, 0) and run.sample < last_input < n_samples
        if n_samples != run.n_samples or not continues:
            raise ValueError(f"inputs {first_input}..{last_input} do not continue a run of {run.n_samples} samples"
                             f" at its sample {run.sample}")
        final = last_input == n_samples - 1
        out = np.empty((N_STATES, last_input - run.sample + 1))
        out[:, 0] = run.state
        run.t_s, self._h, written = advance_steps(
            self.y, run.f, run.ft, run.jac, run.t_s, self._h, run.origin_s, self.dt, first_input, xs, vs, accs,
            run.origin_s + (n_samples - 1) * self.dt, final, run.sample, self._constants, self.rtol, self.max_step_s,
            STATE_NOMINALS, out, self.stats, None, None, None, None)
        states = np.ascontiguousarray(out[:, :written + 1])
        latest = run.sample
        run.sample += written
        run.state[:] = states[:, -1]
        if final:
            self._run = None
            self.time_s = float(run.origin_s + (n_samples - 1) * self.dt)
            self._last_input = (float(xs[-1]), float(vs[-1]), float(accs[-1]))
        return latest, states

    def part_block(self, first: int, states: np.ndarray, displacement_m: np.ndarray, velocity_m_s: np.ndarray,
                   sums: WindowSums | None = None) -> Block:
        """The Block of run_part's states from the run's sample first on (displacement_m and
        velocity_m_s at those samples); states used up. sums as run_from_present's."""
        derived = np.empty((N_CHANNELS, states.shape[1]))
        derive_block(states, displacement_m, velocity_m_s, self._constants, derived, sums)  # uses states up
        return Block(self._parts_origin_s, self.dt, first, displacement_m, velocity_m_s, derived)

    def _block(self, xs: np.ndarray, vs: np.ndarray, accs: np.ndarray, first: int,
               sums: WindowSums | None = None) -> Block:
        """Integrate over the inputs xs[k] at time_s + k dt, k = 1..n; the block's samples
        from k = first. The states and channels are computed from the present sample on
        either way (one array layout for the compiled code, whose loops vectorise over
        contiguous rows), and the block left out the present one's when first is 1."""
        n = len(xs) - 1
        states = np.empty((N_STATES, n + 1))  # channel-major: each state's samples contiguous
        states[:, 0] = self.y
        self._h = integrate(self.y, self.time_s, self.dt, xs, vs, accs, self._constants, self.rtol,
                            self._h, self.max_step_s, STATE_NOMINALS, states, self.stats)
        derived = np.empty((N_CHANNELS, n + 1))
        derive_block(states, xs, vs, self._constants, derived, sums)  # uses states up
        block = Block(self.time_s, self.dt, first, xs[first:], vs[first:], derived[:, first:])
        self.time_s = float(self.time_s + n * self.dt)
        self._last_input = (float(xs[-1]), float(vs[-1]), float(accs[-1]))
        return block


class _RunInProgress:
    """A run in parts (Simulator.run_part) between two parts: where its last step ended and
    the next starts (time t_s; the state is the Simulator's y; the rates f, their time
    derivative ft and the Jacobian jac there), and its latest sample returned (index and state)."""

    def __init__(self, origin_s: float, n_samples: int, y: np.ndarray) -> None:
        self.origin_s = origin_s
        self.n_samples = n_samples
        self.t_s = origin_s
        self.f = np.empty(N_STATES)
        self.ft = np.empty(N_STATES)
        self.jac = np.empty((N_STATES, N_STATES))
        self.sample = 0
        self.state = y.copy()


__all__ = ["Block", "Simulator", "STATE_NAMES"]
