"""Runs of a simulated rig that changes while it records, for the watch's tests and bench.

The rig is a random variant (tests/diagnose_rig.py's ``rig_truth``: every open choice of
daq/sim/variants.py drawn, the identified values scattered), so the nominal model the watch
predicts with is off it by a steady amount, as it is off a real rig. It runs a sine at
the rig's tolerance (daq/sim/rig.py's RIG_RTOL) after ``SETTLE_S`` and records what a
sensor node would (tests/diagnose_rig.py's ``measure``: white noise and the 14-bit ADC).
While it records, its parameters step or ramp (``Change``: new overrides from a time on,
the model continued from its state), a sensor's gain steps (``GainStep``), or a channel's
noise bursts (``Burst``). The truth stays here: the watch sees the recorded run only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from daq.sim.rig import RIG_RTOL
from model import Simulator, Sine, load_parameters
from model.comparison.measured_run import MeasuredRun
from tests.diagnose_rig import RECORDED, measure, rig_truth

SETTLE_S = 5.0
RATE_HZ = 2000.0
BLOCK_S = 0.1


@dataclass(frozen=True)
class Change:
    """From time_s (after the record's start) on, these overrides on top of the rig's."""

    time_s: float
    overrides: dict[str, float]


@dataclass(frozen=True)
class GainStep:
    time_s: float
    channel: str
    gain: float
    """Relative: 0.02 reads 2 % high."""


@dataclass(frozen=True)
class Burst:
    start_s: float
    stop_s: float
    channel: str
    factor: float
    """The channel's noise is this many times its usual within [start_s, stop_s)."""


@dataclass(frozen=True)
class Recording:
    seed: int
    duration_s: float
    load_ohm: float = 20.0
    accumulator_l: float = 0.32
    frequency_hz: float = 1.0
    amplitude_m: float = 0.025
    changes: Sequence[Change] = ()
    gains: Sequence[GainStep] = ()
    bursts: Sequence[Burst] = ()
    rate_hz: float = RATE_HZ
    truth: dict[str, float] = field(default_factory=dict)
    """Overrides on top of rig_truth(seed, 'none') from the start (none: the variant alone)."""


def rig(seed: int) -> dict[str, float]:
    """The variant rig of a seed (no hidden effect)."""
    return rig_truth(seed, "none")[0]


def record(spec: Recording, run_id: str = "watched") -> MeasuredRun:
    """The recording as a MeasuredRun (time from 0 at the end of the settling)."""
    base = {**rig(spec.seed), **spec.truth}
    nominal = load_parameters()
    drive = Sine(spec.frequency_hz, spec.amplitude_m)
    dt = 1.0 / spec.rate_hz
    n_settle, n = int(round(SETTLE_S * spec.rate_hz)), int(round(spec.duration_s * spec.rate_hz)) + 1
    pending = sorted(spec.changes, key=lambda c: c.time_s)
    sim = _simulator(nominal.with_values(base, origin="hidden"), spec, drive, 0.0)
    sim.advance(*drive.sample(dt * np.arange(1, n_settle + 1)))
    true: dict[str, list[np.ndarray]] = {c: [] for c in RECORDED}
    k, block = 0, int(round(BLOCK_S * spec.rate_hz))
    first = sim.run_from_present(*drive.sample(np.array([n_settle * dt])))
    for c in RECORDED:
        true[c].append(first.channels[c])
    while k < n - 1:
        if pending and pending[0].time_s <= k * dt:
            change = pending.pop(0)
            state, time_s = sim.y.copy(), sim.time_s
            sim = _simulator(nominal.with_values({**base, **change.overrides}, origin="hidden"), spec, drive,
                             (n_settle + k) * dt)
            sim.y[:], sim.time_s = state, time_s
            continue
        upto = min(n - 1, k + block, *(int(np.ceil(c.time_s * spec.rate_hz)) for c in pending[:1]))
        upto = max(upto, k + 1)
        out = sim.advance(*drive.sample((n_settle + np.arange(k + 1, upto + 1)) * dt))
        for c in RECORDED:
            true[c].append(out.channels[c])
        k = upto
    t = np.arange(n) * dt
    channels = {c: np.concatenate(v) for c, v in true.items()}
    return MeasuredRun(run_id, "sine", t, _measured(spec, t, channels), spec.rate_hz, spec.load_ohm,
                       spec.accumulator_l, spec.frequency_hz, spec.amplitude_m)


def _simulator(params, spec: Recording, drive: Sine, at_s: float) -> Simulator:
    x, v, a = drive.sample(np.array([at_s]))
    sim = Simulator(params, spec.accumulator_l, spec.rate_hz, initial_displacement_m=float(x[0]),
                    initial_velocity_m_s=float(v[0]), initial_acceleration_m_s2=float(a[0]), rtol=RIG_RTOL)
    sim.set_load_ohm(spec.load_ohm)
    return sim


def _measured(spec: Recording, t: np.ndarray, true: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    rng = np.random.default_rng([spec.seed, 23])
    out = {}
    for c, values in true.items():
        gained = values.copy()
        for g in spec.gains:
            if g.channel == c:
                gained = np.where(t >= g.time_s, gained * (1.0 + g.gain), gained)
        out[c] = measure(c, t, gained, rng, 0.0)
        for b in spec.bursts:
            if b.channel == c:
                inside = (t >= b.start_s) & (t < b.stop_s)
                extra = measure(c, t, gained, rng, 0.0) - gained
                out[c] = np.where(inside, out[c] + (b.factor - 1.0) * extra, out[c])
    return out


def watched_campaign(name: str, tag: str, record_s: float, good_cycles: int, settle_s: float = 3.0,
                     warn_hours: float | None = None, stop_hours: float | None = None) -> str:
    """A campaign file of one 1 Hz sine run on the simulated rig over python-can's virtual
    bus (channel regen-NAME-TAG), watched after good_cycles; the [watch] table's defaults
    unless warn_hours / stop_hours are given."""
    hours = "".join(f"{key} = {value}\n" for key, value in (("warn_hours", warn_hours), ("stop_hours", stop_hours))
                    if value is not None)
    return f"""\
name = "{name}"
description = "one sine run watched against the model"
sample_rate_hz = 1000
settle_s = {settle_s}
record_s = {record_s}
manual_step_s = 60

[bus]
interface = "virtual"
channel = "regen-{name}-{tag}"

[simulated_rig]
noise_counts = 3.0
seed = 5
variant = "random"

[watch]
good_cycles = {good_cycles}
{hours}
[[blocks]]
name = "sine"
kind = "sweep"
excitations = [{{ frequency_hz = 1.0, amplitude_m = 0.025 }}]
load_ohm = [20]
accumulator_l = [0.32]
"""
