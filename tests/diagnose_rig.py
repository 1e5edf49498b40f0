"""A simulated rig with hidden effects, recording small campaigns for the diagnosis tests.

The rig is the model with parameter overrides the diagnosis never sees (the run files
carry the nominal parameter snapshot, and the diagnosis reads none), plus what the
measurement does: an optional time offset per channel (a sensor skew), white noise, and
the 14-bit ADC of daq/adc.py over each channel's contract range (daq/channels.py).
Until campaign/execute.py records through the CAN path, this is how the tests record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from campaign.simulated_run import run_conditions
from daq.adc import counts_to_physical, physical_to_counts
from daq.channels import CHANNEL_BY_NAME
from daq.runfile import ChannelInfo, write_run
from model import Experiment, Sine, load_parameters, simulate

RECORDED = ("displacement_m", "velocity_m_s", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa",
            "speed_rad_s", "voltage_v", "current_a")
LOADS_OHM = (11.0, 20.0, 30.0, 40.0)
ACCUMULATORS_L = (0.16, 0.5)
RIG_RTOL = 1e-6
"""The rig is physics, not numerics: integrated tightly enough that its own integration
error (about 0.3 % of speed at the model's default 1e-4) is not an effect to find."""
NOISE_FRACTION = 2e-4
"""White noise per channel, as a fraction of its full scale (0.5 LSB-ish at 14 bits: 3.3 counts)."""


def record_campaign(root: Path, hidden: dict[str, float] | None = None, skew_s: dict[str, float] | None = None,
                    seed: int = 0, duration_s: float = 4.0, loads_ohm=LOADS_OHM, accumulators_l=ACCUMULATORS_L,
                    frequency_hz: float = 1.0, amplitude_m: float = 0.025) -> Path:
    """One run per load x accumulator, 10 kHz, into root; returns root."""
    nominal = load_parameters()
    truth = nominal.with_values(hidden or {}, origin="hidden")
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    for acc in accumulators_l:
        for load in loads_ohm:
            exp = Experiment("sine", Sine(frequency_hz, amplitude_m), load, acc, duration_s)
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
