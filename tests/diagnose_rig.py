"""Small campaigns recorded with hidden effects, for the diagnosis tests and benchmark.

``record_through_can`` is the real path: the campaign runs through campaign/execution/execute.py on
the simulated rig (the model with parameter overrides the host never sees, daq/sim/)
over python-can's virtual CAN FD bus into HDF5 run files, with white noise on every
channel and the 14-bit ADC. The run files carry the campaign's nominal parameter
snapshot; the diagnosis reads none.

``record_direct`` writes run files straight from model.simulate, with what a measurement
adds that the simulated rig does not have: a time offset per channel (a sensor skew).
Its rig is integrated tightly (``RIG_RTOL``): the rig is physics, not numerics, so its own
integration error (about 0.3 % of speed at the model's default tolerance) is no effect
to find.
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
from model import Experiment, Sine, load_parameters, simulate

RECORDED = ("displacement_m", "velocity_m_s", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa",
            "speed_rad_s", "voltage_v", "current_a")
LOADS_OHM = (11.0, 20.0, 40.0)
ACCUMULATORS_L = (0.16, 0.5)
RIG_RTOL = 1e-6
NOISE_FRACTION = 2e-4
"""White noise per channel as a fraction of its full scale: about 3 ADC counts."""

CAMPAIGN = """\
name = "diagnose"
description = "a small campaign with a hidden effect, for the diagnosis"
sample_rate_hz = 10000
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


VARIANT_SCATTER = {"c_v_nm_s_rad": 0.15, "k_t": 0.02, "k_v": 0.02, "r_in_ohm": 0.05, "eta_v_nominal": 0.04}
"""Relative half-width of each paper parameter's uniform scatter in a rig variant."""


def draw_variant(seed: int) -> dict[str, float]:
    """A rig that is not the model: the paper's identified values scattered (uniformly,
    seeded) by ``VARIANT_SCATTER``, no generator drag (C_gen = 0, an open choice of the
    paper) and no leakage through a closed check valve (Eqs 8-9 give none). The tank
    pressure stays the nominal one: it is a mechanism of the library (return_pressure),
    hidden on its own."""
    rng = np.random.default_rng([seed, 9])
    nominal = load_parameters()
    scattered = {name: nominal[name] * (1.0 + rng.uniform(-s, s)) for name, s in VARIANT_SCATTER.items()}
    return {**scattered, "c_gen_nm_s_rad": 0.0, "valve_leak_m3_s_pa": 0.0}


def noise_std() -> dict[str, float]:
    return {c: NOISE_FRACTION * (CHANNEL_BY_NAME[c].high - CHANNEL_BY_NAME[c].low) for c in RECORDED}


def record_through_can(root: Path, hidden: dict[str, float] | None = None, seed: int = 0, record_s: float = 3.0,
                       settle_s: float = 0.5, loads_ohm=LOADS_OHM, accumulators_l=ACCUMULATORS_L,
                       identifiable: bool = False) -> Path:
    """The campaign recorded by `regen run`'s code path on the simulated rig (with the
    open-circuit and offline runs identification needs, if identifiable); returns the archive."""
    root.mkdir(parents=True, exist_ok=True)
    spec = root.parent / f"{root.name}.toml"
    spec.write_text(CAMPAIGN.format(settle_s=settle_s, record_s=record_s, tag=f"{root.name}-{seed}",
                                    loads=list(loads_ohm), accumulators=list(accumulators_l))
                    + (IDENTIFICATION_BLOCKS if identifiable else ""))
    options = SimOptions(hidden_overrides=hidden or {}, realism=Realism(noise_std=noise_std(), seed=seed))
    archive = root / "archive"
    run_campaign(spec, archive, sim_options=options)
    return archive


def record_direct(root: Path, hidden: dict[str, float] | None = None, skew_s: dict[str, float] | None = None,
                  seed: int = 0, duration_s: float = 3.0, loads_ohm=LOADS_OHM, accumulators_l=ACCUMULATORS_L) -> Path:
    """One run per load x accumulator from rest, 10 kHz, straight into run files; returns root."""
    nominal = load_parameters()
    truth = nominal.with_values(hidden or {}, origin="hidden")
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    for acc in accumulators_l:
        for load in loads_ohm:
            exp = Experiment("sine", Sine(1.0, 0.025), load, acc, duration_s)
            sol = simulate(truth, exp, rtol=RIG_RTOL)
            channels = {c: measure(c, sol.time_s, sol.channels[c], rng, (skew_s or {}).get(c, 0.0)) for c in RECORDED}
            run_id = f"r{int(load)}_{int(round(acc * 100)):03d}"
            write_run(root / f"{run_id}.h5", sol.time_s, channels, run_conditions(sol.conditions), kind="sine",
                      sample_rate_hz=10_000.0, run_id=run_id, campaign_id="hidden",
                      channel_info=[ChannelInfo.nominal(c) for c in RECORDED],
                      parameters_toml=nominal.to_toml("nominal parameters (the rig's truth is hidden)"))
    return root


def measure(name: str, t: np.ndarray, values: np.ndarray, rng: np.random.Generator, skew_s: float) -> np.ndarray:
    """What the rig records of a true signal: delayed, noisy, 14-bit."""
    ch = CHANNEL_BY_NAME[name]
    delayed = np.interp(t - skew_s, t, values) if skew_s else values
    noisy = delayed + rng.normal(0.0, NOISE_FRACTION * (ch.high - ch.low), t.size)
    return counts_to_physical(ch, physical_to_counts(noisy[:, None], [ch])[:, 0])
