"""A simulated run written in the run-file format the rig records (daq/runfile.py), so
simulated and measured runs are read, identified and reported alike."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from daq.channels import CHANNEL_NAMES
from daq.runfile import write_run
from model import ParameterSet, Solution
from model.units import rad_s_to_rpm

RUN_KINDS = {"sine": "sine", "road": "road", "open_circuit": "open_circuit",
             "offline_generator": "offline_generator", "displacement": "sine"}


def run_conditions(conditions: dict) -> dict:
    """The model's conditions under the run file's unit-named keys."""
    speed = conditions.get("drive_speed_rad_s")
    out = {
        "frequency_hz": conditions.get("frequency_hz"),
        "amplitude_m": conditions.get("amplitude_m"),
        "load_ohm": conditions.get("load_ohm"),
        "accumulator_l": conditions.get("accumulator_l"),
        "drive_speed_rpm": None if speed is None else rad_s_to_rpm(speed),
        "source": "simulation",
    }
    for key in ("road_class", "speed_m_s", "seed"):
        if key in conditions:
            out[key] = conditions[key]
    return out


def write_solution(path: Path, solution: Solution, params: ParameterSet, run_id: str | None = None,
                   channels: dict[str, np.ndarray] | None = None) -> Path:
    """Write the measured channels of a simulated run; hydraulic channels of an offline
    run (NaN: disconnected) are left out, as the rig records none there. `channels`
    replaces the solution's own (e.g. the same channels with measurement noise added)."""
    source = solution.channels if channels is None else channels
    channels = {name: source[name] for name in CHANNEL_NAMES
                if name in source and np.all(np.isfinite(source[name]))}
    kind = solution.conditions["kind"]
    if kind != "offline_generator":
        channels.pop("torque_nm", None)
    return write_run(path, solution.time_s, channels, run_conditions(solution.conditions),
                     kind=RUN_KINDS[kind], sample_rate_hz=solution.sample_rate_hz, run_id=run_id,
                     parameters_toml=params.to_toml(f"parameter set {params.name} used for this simulation"),
                     notes="simulated by regen's model (model/)")
