"""A simulated run written in the run-file format the rig records (daq/runfile.py), so
simulated and measured runs are read, identified and reported alike."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from daq.channels import CHANNEL_NAMES
from daq.runfile import ChannelInfo, RunWriter, write_run
from model import ParameterSet, Solution
from model.units import rad_s_to_rpm

FILED_AS = {"displacement": "sine"}
"""A simulated run's kind -> the run file's, where they differ (else the same)."""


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
    """Write the measured channels of a simulated run (recorded_channels). `channels`
    replaces the solution's own (e.g. the same channels with measurement noise added)."""
    source = solution.channels if channels is None else channels
    kind = solution.conditions["kind"]
    return write_run(path, solution.time_s, {name: source[name] for name in recorded_channels(kind, source)},
                     run_conditions(solution.conditions), kind=FILED_AS.get(kind, kind), sample_rate_hz=solution.sample_rate_hz,
                     run_id=run_id, parameters_toml=_parameters_snapshot(params), notes=NOTES)


NOTES = "simulated by regen's model (model/)"


def recorded_channels(kind: str, channels: Mapping[str, np.ndarray]) -> list[str]:
    """The channels of daq/channels.py a simulated run's file records: those the model
    gives that are finite throughout `channels` (an offline run's hydraulic channels are
    NaN, disconnected: the rig records none there), torque_nm only on an offline run."""
    return [name for name in CHANNEL_NAMES if name in channels and np.all(np.isfinite(channels[name]))
            and (name != "torque_nm" or kind == "offline_generator")]


def _parameters_snapshot(params: ParameterSet) -> str:
    return params.to_toml(f"parameter set {params.name} used for this simulation")


class RunFileStream:
    """A simulated run written to its run file block by block as model/streaming.py hands
    the blocks over (call it with each block's channels), in memory bounded whatever the
    run's duration: a RunWriter (crash-safe, SWMR, daq/runfile/writer.py) opened at the
    first block, which chooses the recorded channels (recorded_channels over that block).
    As a context manager: complete (renamed to `path`) on leaving, removed if the run fails,
    so that a failed simulation leaves no file behind (it is simulated again, not resumed)."""

    CHUNK_SAMPLES = 100_000
    """The run file's chunk: the samples each channel is written by (write_run's)."""

    def __init__(self, path: Path, params: ParameterSet, conditions: dict, sample_rate_hz: float) -> None:
        self._path = path
        self._params = params
        self._conditions = conditions
        self._sample_rate_hz = sample_rate_hz
        self._writer: RunWriter | None = None
        self._names: list[str] = []
        self.path: Path | None = None
        """The run file once written."""

    def __call__(self, channels: Mapping[str, np.ndarray]) -> None:
        if self._writer is None:
            self._writer = self._open(channels)
        self._writer.append({name: channels[name] for name in self._names})

    def _open(self, channels: Mapping[str, np.ndarray]) -> RunWriter:
        kind = self._conditions["kind"]
        self._names = recorded_channels(kind, channels)
        return RunWriter(self._path, run_id=self._path.stem, campaign_id="", kind=FILED_AS.get(kind, kind),
                         conditions=run_conditions(self._conditions), sample_rate_hz=self._sample_rate_hz,
                         started_utc=None, channels=[ChannelInfo.uncalibrated(name) for name in self._names],
                         parameters_toml=_parameters_snapshot(self._params), notes=NOTES,
                         chunk_samples=self.CHUNK_SAMPLES)

    def __enter__(self) -> RunFileStream:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._writer is None:
            return
        if exc is None:
            self.path = self._writer.close(complete=True)
            return
        self._writer.close(complete=False, reason=repr(exc)).unlink(missing_ok=True)
