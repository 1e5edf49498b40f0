"""Small campaigns recorded by random rig variants with hidden effects, for the diagnosis
tests and benchmark.

A rig (``rig_truth``) is drawn from daq/sim/variants.py: every open choice of
``draw_variant`` (refill-valve preload, closed-valve leakage, the accumulator's switch-on,
node volume, hose loss on delivery, C_gen, J_t, eta_v), the paper's identified values
scattered by ``VARIANT_SCATTER`` (the variants keep them nominal), and the case's hidden
effect on top: a library mechanism drawn by ``draw_mechanisms`` (clearly present), the
tank pressure (``return_pressure``, from its variant range, at least ``MIN_TANK_OFFSET_PA``
away from the nominal 1 bar) or the windage (the upper half of its variant range). Two
open choices are set aside outside their own case: the tank pressure, a library mechanism
of its own (a variant with it drawn is not a null variant), and the windage, the effect
no one listed. The truth is returned to the test; the diagnosis sees the run files only,
and the paper's parameter set as its nominal model.

``record_through_can`` is the real path: the campaign runs through
campaign/execution/execute.py on the simulated rig (the model with the hidden overrides,
at the rig's own tolerance, daq/sim/) over python-can's virtual CAN FD bus into HDF5 run
files, with white noise on every channel and the 14-bit ADC. ``record_direct`` writes run
files straight from model.simulate at the rig's tolerance (daq/sim/rig.py's RIG_RTOL), from
rest, with what a measurement adds that the simulated rig does not have: a time offset per
channel (a sensor skew). Runs are short (``RECORD_S``) and sampled at ``SAMPLE_RATE_HZ``:
the diagnosis compares at 1 kHz, so a 10 kHz recording only costs time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from campaign.execution.execute import SimOptions, run_campaign
from campaign.execution.simulated_run import run_conditions
from daq.adc import counts_to_physical, physical_to_counts
from daq.channels import CHANNEL_BY_NAME
from daq.runfile import ChannelInfo, write_run
from daq.sim import Realism
from daq.sim.rig import RIG_RTOL
from daq.sim.variants import VARIANT_RANGES, draw_mechanisms, draw_variant
from model import Experiment, Sine, load_parameters, simulate

RECORDED = ("displacement_m", "velocity_m_s", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa",
            "speed_rad_s", "voltage_v", "current_a")
LOADS_OHM = (11.0, 20.0, 40.0)
ACCUMULATORS_L = (0.16, 0.5)
RECORD_S = 2.0
SAMPLE_RATE_HZ = 2000.0
NOISE_FRACTION = 2e-4
"""White noise per channel as a fraction of its full scale: about 3 ADC counts."""
TANK, WINDAGE_NAME = "return_gauge_pa", "quadratic_drag_nm_s2_rad2"
MIN_TANK_OFFSET_PA = 0.4e5
"""A hidden tank pressure at least this far from the nominal 1 bar (clearly present)."""
VARIANT_SCATTER = {"c_v_nm_s_rad": 0.15, "k_t": 0.02, "k_v": 0.02, "r_in_ohm": 0.05}
"""Relative half-width of each identified paper parameter's uniform scatter in a rig
(daq/sim/variants.py draws J_t and eta_v; it keeps these nominal)."""


def rig_truth(seed: int, case: str, structure: bool = False) -> tuple[dict[str, float], dict[str, float]]:
    """(the rig's sealed overrides: variant and hidden effect, the hidden effect alone) for
    a case: a library mechanism id, "return_pressure", "windage" or "none". structure: the
    variant's structural differences from the model's laws too (daq/sim/variants.py's
    STRUCTURAL_CHOICES, drawn from their own stream: the other draws stay the same)."""
    drawn = draw_variant(seed, mechanisms=False, structure=structure)
    variant = {k: v for k, v in drawn.items() if k not in (TANK, WINDAGE_NAME)}
    rng = np.random.default_rng([seed, 9])
    nominal = load_parameters()
    variant.update({name: nominal[name] * (1.0 + rng.uniform(-s, s)) for name, s in VARIANT_SCATTER.items()})
    hidden = _hidden(seed, case, float(nominal[TANK]))
    return {**variant, **hidden}, hidden


def _hidden(seed: int, case: str, nominal_tank_pa: float) -> dict[str, float]:
    if case == "none":
        return {}
    rng = np.random.default_rng([seed, 23])
    if case == "return_pressure":
        tank = VARIANT_RANGES[TANK]
        value = tank.draw(rng)
        while abs(value - nominal_tank_pa) < MIN_TANK_OFFSET_PA:
            value = tank.draw(rng)
        return {TANK: value}
    if case == "windage":
        drag = VARIANT_RANGES[WINDAGE_NAME]
        return {WINDAGE_NAME: float(rng.uniform(0.5 * (drag.low + drag.high), drag.high))}
    return draw_mechanisms(seed, [case])


CAMPAIGN = """\
name = "diagnose"
description = "a small campaign with a hidden effect, for the diagnosis"
sample_rate_hz = {rate}
settle_s = {settle_s}
record_s = {record_s}
manual_step_s = 60

[rig]
name = "simulated rig"
accumulators_l = {accumulators}

[bus]
interface = "virtual"
channel = "regen-diagnose-{tag}"

[[blocks]]
name = "sweep"
kind = "sweep"
excitations = [{{ frequency_hz = 1.0, amplitude_m = 0.025 }}]
load_ohm = {loads}
accumulator_l = {accumulators}
"""
IDENTIFICATION_BLOCKS = """
[[blocks]]
name = "open-circuit"
kind = "open_circuit"
excitations = [{ frequency_hz = 1.0, amplitude_m = 0.020 }, { frequency_hz = 1.0, amplitude_m = 0.025 }]
accumulator_l = [0.16]

[[blocks]]
name = "offline"
kind = "offline_generator"
drive_speed_rpm = [300, 600, 900]
load_ohm = [20, 40]
settle_s = 0.5
record_s = 2.0
"""
"""The runs identification needs besides loaded ones (Section 4: open circuit, offline)."""


def noise_std() -> dict[str, float]:
    return {c: NOISE_FRACTION * (CHANNEL_BY_NAME[c].high - CHANNEL_BY_NAME[c].low) for c in RECORDED}


def record_through_can(root: Path, hidden: dict[str, float] | None = None, seed: int = 0, record_s: float = RECORD_S,
                       settle_s: float = 0.5, loads_ohm=LOADS_OHM, accumulators_l=ACCUMULATORS_L,
                       identifiable: bool = False) -> Path:
    """The campaign recorded by `regen run`'s code path on the simulated rig (with the
    open-circuit and offline runs identification needs, if identifiable); returns the archive."""
    root.mkdir(parents=True, exist_ok=True)
    spec = root.parent / f"{root.name}.toml"
    spec.write_text(CAMPAIGN.format(settle_s=settle_s, record_s=record_s, tag=f"{root.name}-{seed}", rate=SAMPLE_RATE_HZ,
                                    loads=list(loads_ohm), accumulators=list(accumulators_l))
                    + (IDENTIFICATION_BLOCKS if identifiable else ""))
    options = SimOptions(hidden_overrides=hidden or {}, realism=Realism(noise_std=noise_std(), seed=seed))
    archive = root / "archive"
    run_campaign(spec, archive, sim_options=options)
    return archive


def record_direct(root: Path, hidden: dict[str, float] | None = None, skew_s: dict[str, float] | None = None,
                  seed: int = 0, duration_s: float = RECORD_S, loads_ohm=LOADS_OHM, accumulators_l=ACCUMULATORS_L,
                  frequencies_hz=(1.0,), open_circuit_amplitudes_m=(), sample_rate_hz: float = SAMPLE_RATE_HZ) -> Path:
    """One sine run of 25 mm per frequency x load x accumulator, and one open-circuit run
    at 1 Hz per amplitude (on the smallest accumulator), from rest at the rig's tolerance,
    straight into run files; returns root."""
    nominal = load_parameters()
    truth = nominal.with_values(hidden or {}, origin="hidden")
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    runs = [(f, 0.025, load, acc) for f in frequencies_hz for acc in accumulators_l for load in loads_ohm]
    runs += [(1.0, amplitude, None, min(accumulators_l)) for amplitude in open_circuit_amplitudes_m]
    for frequency, amplitude, load, acc in runs:
        kind = "sine" if load is not None else "open_circuit"
        exp = Experiment(kind, Sine(frequency, amplitude), load, acc, duration_s)
        sol = simulate(truth, exp, sample_rate_hz, rtol=RIG_RTOL)
        recorded = [c for c in RECORDED if load is not None or c != "current_a"]
        channels = {c: measure(c, sol.time_s, sol.channels[c], rng, (skew_s or {}).get(c, 0.0)) for c in recorded}
        run_id = _run_id(frequency, amplitude, load, acc, len(frequencies_hz) > 1)
        write_run(root / f"{run_id}.h5", sol.time_s, channels, run_conditions(sol.conditions), kind=kind,
                  sample_rate_hz=sample_rate_hz, run_id=run_id, campaign_id="hidden",
                  channel_info=[ChannelInfo.nominal(c) for c in recorded],
                  parameters_toml=nominal.to_toml("nominal parameters (the rig's truth is hidden)"))
    return root


def _run_id(frequency: float, amplitude: float, load: float | None, acc: float, by_frequency: bool) -> str:
    if load is None:
        return f"oc{int(round(amplitude * 1000)):02d}"
    run_id = f"r{int(load)}_{int(round(acc * 100)):03d}"
    return f"{run_id}_{int(round(frequency * 100)):03d}" if by_frequency else run_id


def measure(name: str, t: np.ndarray, values: np.ndarray, rng: np.random.Generator, skew_s: float) -> np.ndarray:
    """What the rig records of a true signal: delayed, noisy, 14-bit."""
    ch = CHANNEL_BY_NAME[name]
    delayed = np.interp(t - skew_s, t, values) if skew_s else values
    noisy = delayed + rng.normal(0.0, NOISE_FRACTION * (ch.high - ch.low), t.size)
    return counts_to_physical(ch, physical_to_counts(noisy[:, None], [ch])[:, 0])


def affected_channel(seed: int, case: str, held_out: dict[str, list[float]], channels: list[str],
                     structure: bool = False) -> str:
    """The channel the case's hidden effect moves most against its noise on the held-out
    conditions (``held_out``: condition -> levels, the diagnosis's split): the rig simulated
    with and without the effect, RMS of the difference over the noise, RMS over the runs.
    The judge's knowledge (it needs the truth), never the diagnosis's."""
    truth, hidden = rig_truth(seed, case, structure)
    without = {k: v for k, v in truth.items() if k not in hidden}
    nominal = load_parameters()
    rigs = nominal.with_values(truth, origin="hidden"), nominal.with_values(without, origin="hidden")
    noise = noise_std()
    score = dict.fromkeys(channels, 0.0)
    runs = [(load, acc) for acc in ACCUMULATORS_L for load in LOADS_OHM
            if load in held_out.get("load_ohm", [load]) and acc in held_out.get("accumulator_l", [acc])]
    for load, acc in runs:
        exp = Experiment("sine", Sine(1.0, 0.025), load, acc, RECORD_S)
        a, b = (simulate(rig, exp, 1000.0, rtol=RIG_RTOL).channels for rig in rigs)
        for c in channels:
            score[c] += float(np.mean((a[c] - b[c]) ** 2)) / noise[c] ** 2 / len(runs)
    return max(score, key=lambda c: score[c])
