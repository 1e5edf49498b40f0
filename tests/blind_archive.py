"""A simulated rig with secret parameters records a small identification campaign.

The true parameters are drawn at random (seeded) around the paper's; the runs are
simulated with model.simulate, their measured channels given Gaussian noise and the
14-bit ADC's quantisation (daq/adc.py), and written as run files by
campaign.execution.simulated_run.write_solution. The parameter snapshot a simulated run file
carries is then removed: the identification sees nothing but what a rig records.

Built once per test session into a folder shared by tests/test_identify.py and
tests/test_etav.py (a marker file says it is complete).
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from campaign.execution.simulated_run import write_solution
from daq.adc import counts_to_physical, physical_to_counts
from daq.channels import CHANNEL_BY_NAME
from model import Experiment, Hold, ParameterSet, Sine, load_parameters, simulate
from model.units import rpm_to_rad_s
from tests.cli import run_regen

SEED = 20160386
NOISE_COUNTS = 2.0
"""Gaussian noise on every measured channel, in ADC counts (1 count = 1/16383 of the range)."""
SINE_S = 6.0
OFFLINE_S = 2.0
SPREAD = {
    "k_v": 0.10, "k_t": 0.10, "r_in_ohm": 0.20, "c_v_nm_s_rad": 0.25, "j_t_kg_m2": 0.30, "c_gen_nm_s_rad": 0.30,
}
"""Relative half-width of the uniform draw around the paper's value."""

SINE_RUNS = [  # run id, frequency_hz, amplitude_m, load_ohm (None: open circuit), accumulator_l
    ("sine-11ohm", 1.0, 0.025, 11.0, 0.16),
    ("sine-40ohm", 1.0, 0.025, 40.0, 0.16),
    ("sine-20ohm-20mm", 1.0, 0.020, 20.0, 0.16),
    ("sine-20ohm-032l", 1.0, 0.025, 20.0, 0.32),
    ("open-20mm", 1.0, 0.020, None, 0.16),
    ("open-25mm", 1.0, 0.025, None, 0.16),
]
OFFLINE_RUNS = [(f"offline-{rpm}rpm-{load:g}ohm", rpm, load) for rpm in (300, 600) for load in (11.0, 30.0)]


def true_parameters(seed: int = SEED) -> ParameterSet:
    """The secret rig: the paper's set with k_V, k_T, R_in, C_v, J_t, C_gen and the
    leakage (eta_v_nominal) drawn at random."""
    rng = np.random.default_rng(seed)
    base = load_parameters()
    drawn = {name: base[name] * (1.0 + rng.uniform(-s, s)) for name, s in SPREAD.items()}
    drawn["eta_v_nominal"] = rng.uniform(0.78, 0.92)
    return base.with_values(drawn, origin="blind check: drawn at random")


def experiments() -> dict[str, Experiment]:
    runs = {
        run_id: Experiment("sine" if load else "open_circuit", Sine(f, s), load, acc, SINE_S)
        for run_id, f, s, load, acc in SINE_RUNS
    }
    for run_id, rpm, load in OFFLINE_RUNS:
        runs[run_id] = Experiment("offline_generator", Hold(), load, 0.16, OFFLINE_S, drive_speed_rad_s=rpm_to_rad_s(rpm))
    return runs


def measured(values: np.ndarray, name: str, rng: np.random.Generator) -> np.ndarray:
    """What the 14-bit DAQ reads: noise of NOISE_COUNTS, then rounding to counts."""
    channel = CHANNEL_BY_NAME[name]
    step = (channel.high - channel.low) / (2**14 - 1)
    noisy = values + rng.normal(0.0, NOISE_COUNTS * step, values.shape)
    return counts_to_physical(channel, physical_to_counts(noisy[:, None], [channel])[:, 0])


def build(folder: Path, seed: int = SEED) -> tuple[Path, dict]:
    """The archive folder and the truth: parameters and, per run, the simulator's channels
    needed to check the identification (the exact flows and powers)."""
    archive = folder / "archive"
    truth_file = folder / "truth.npz"
    if (folder / "complete").exists():
        return archive, _load_truth(truth_file)
    archive.mkdir(parents=True, exist_ok=True)
    params = true_parameters(seed)
    rng = np.random.default_rng(seed + 1)
    truth: dict[str, np.ndarray] = {}
    for run_id, experiment in experiments().items():
        solution = simulate(params, experiment)
        channels = dict(solution.channels)
        for name in CHANNEL_BY_NAME:
            if name in channels and np.all(np.isfinite(channels[name])):
                channels[name] = measured(channels[name], name, rng)
        path = write_solution(archive / f"{run_id}.h5", solution, params, run_id, channels=channels)
        with h5py.File(path, "r+") as h5:
            del h5["snapshots/parameters_toml"]
        for name in TRUTH_CHANNELS:
            truth[f"{run_id}/{name}"] = solution.channels[name]
        truth[f"{run_id}/time_s"] = solution.time_s
    np.savez(truth_file, **truth)
    (folder / "parameters.json").write_text(json.dumps(params.values()))
    (folder / "complete").write_text("")
    return archive, _load_truth(truth_file)


TRUTH_CHANNELS = (
    "velocity_m_s", "q_motor_geometric_m3_s", "torque_motor_nm", "loss_friction_w", "speed_rad_s",
    "power_in_w", "power_captured_w",
)


def _load_truth(path: Path) -> dict:
    data = np.load(path)
    runs: dict[str, dict[str, np.ndarray]] = {}
    for key in data.files:
        run_id, name = key.split("/")
        runs.setdefault(run_id, {})[name] = data[key]
    params = json.loads((path.parent / "parameters.json").read_text())
    return {"parameters": params, "runs": runs}


def round_trip(folder: Path, archive: Path, fmt: str = "mf4") -> Path:
    """The archive after `regen export --format fmt` and `regen import`, once per session."""
    imported = folder / f"imported-{fmt}"
    if (folder / f"imported-{fmt}-complete").exists():
        return imported
    exported = folder / f"exported-{fmt}"
    for args in (("export", str(archive), "--format", fmt, "--out", str(exported)),
                 ("import", str(exported), "--out", str(imported))):
        proc = run_regen(*args)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    (folder / f"imported-{fmt}-complete").write_text("")
    return imported


def true_mean(run: dict[str, np.ndarray], values: np.ndarray, window_s: tuple[float, float]) -> float:
    """Time average of a simulator channel over the window an analysis reported."""
    t = run["time_s"]
    inside = (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
    return float(np.trapezoid(values[inside], t[inside]) / (t[inside][-1] - t[inside][0]))


def true_eta_v(run: dict[str, np.ndarray], window_s: tuple[float, float], a_cap_m2: float, a_rod_m2: float) -> float:
    """The simulator's own Fig 18 ratio: its geometric motor flow over its exact Q_T."""
    v = run["velocity_m_s"]
    q_t = np.where(v > 0, a_cap_m2 * v, -a_rod_m2 * v)
    return true_mean(run, run["q_motor_geometric_m3_s"], window_s) / true_mean(run, q_t, window_s)
