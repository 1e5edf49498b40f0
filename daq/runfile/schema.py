"""A run file's schema: kinds, dtypes, channel metadata, header checks, provenance.

The layout is documented in docs/runfile.md; writer.py and reader.py both follow it.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np

from daq.channels import ADC_BITS, CHANNEL_BY_NAME
from model.vocabulary import RUN_KINDS

SCHEMA_VERSION = 1


EVENT_KIND_BYTES = 24


PARTIAL_SUFFIX = ".partial"


MESSAGE_BYTES = 512


TRUNCATION_MARK = " [truncated]"


GRID_TOLERANCE = 0.05
"""Largest distance, in sample periods, of a time stamp from the uniform grid."""


EVENT_DTYPE = np.dtype(
    [("t_s", "<f8"), ("utc", "S32"), ("source", "S16"), ("kind", f"S{EVENT_KIND_BYTES}"),
     ("message", f"S{MESSAGE_BYTES}")]
)


GAP_DTYPE = np.dtype([("first_missing_seq", "<u8"), ("count", "<u8"), ("t_s", "<f8")])


CAN_FRAMES_DTYPE = np.dtype([("received", "<u8"), ("sent", "<u8")])
"""`/can_frames`: frames the host read from and sent on the bus during the run."""


class RunFileError(OSError):
    """A file that is not a readable regen run file."""


class TimeGridError(ValueError):
    """Time stamps that are not on a uniform sample grid; ``index`` is the first bad one."""

    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index = index


@dataclass(frozen=True, eq=False)
class RestWindow:
    """Samples recorded with the rig at rest just before the run's motion: the group
    /rest of a run file (docs/runfile.md). ``seq`` numbers them from the window's first
    sample (a jump is a gap); on the run's time axis they lie at
    ``t0_s + seq / sample_rate_hz``, before the run's sample 0."""

    seq: np.ndarray
    channels: Mapping[str, np.ndarray]
    t0_s: float
    sample_rate_hz: float

    @property
    def n_samples(self) -> int:
        return int(self.seq.size)

    @property
    def duration_s(self) -> float:
        """From the first sample to one period past the last one's sequence number."""
        return 0.0 if self.seq.size == 0 else (int(self.seq[-1]) + 1) / self.sample_rate_hz

    def time_s(self) -> np.ndarray:
        return self.t0_s + self.seq / self.sample_rate_hz


@dataclass(frozen=True)
class ChannelInfo:
    """What a reader needs to know about one recorded channel.

    The recorded values are SI and calibrated as daq/adc.py does it:
    ``value = offset + gain * nominal``, where ``nominal`` maps ADC count 0 to
    ``range_low`` and the top count to ``range_high``. ``adc_bits`` 0 and NaN gain and
    offset mean the values did not come through this rig's ADC (simulated or imported).
    """

    name: str
    unit: str
    description: str
    gain: float
    """Dimensionless calibration gain."""
    offset: float
    """Calibration offset, in the channel's unit."""
    adc_bits: int
    range_low: float
    range_high: float

    @property
    def quantisation_step(self) -> float:
        """One ADC count in the channel's unit (NaN when not from the ADC)."""
        if self.adc_bits == 0:
            return math.nan
        return self.gain * (self.range_high - self.range_low) / (2**self.adc_bits - 1)

    @classmethod
    def nominal(cls, name: str, gain: float = 1.0, offset: float = 0.0) -> ChannelInfo:
        """A contract channel (daq/channels.py) read through the 14-bit ADC."""
        ch = CHANNEL_BY_NAME[name]
        return cls(ch.name, ch.unit, ch.description, gain, offset, ADC_BITS, ch.low, ch.high)

    @classmethod
    def uncalibrated(cls, name: str) -> ChannelInfo:
        """A contract channel whose values did not come through this rig's ADC."""
        ch = CHANNEL_BY_NAME[name]
        return cls(ch.name, ch.unit, ch.description, math.nan, math.nan, 0, ch.low, ch.high)


def utc_iso(moment: datetime) -> str:
    """A timezone-aware moment as ISO 8601 UTC with microseconds and a Z."""
    if moment.tzinfo is None:
        raise ValueError(f"time {moment} has no timezone: give it in UTC (tzinfo=timezone.utc)")
    return moment.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


@lru_cache(maxsize=1)
def software_versions() -> dict[str, str]:
    """regen version, git commit of the checkout (if any), Python, h5py, HDF5, numpy."""
    try:
        regen_version = metadata.version("regen")
    except metadata.PackageNotFoundError:
        regen_version = "unknown (not installed)"
    return {
        "regen_version": regen_version,
        "git_commit": _git_commit(Path(__file__).resolve().parents[1]),
        "python_version": platform.python_version(),
        "h5py_version": h5py.__version__,
        "hdf5_version": h5py.version.hdf5_version,
        "numpy_version": np.__version__,
    }


def _git_commit(repo: Path) -> str:
    """HEAD's hash, with ``-dirty`` when tracked files differ; "unknown" without git."""
    try:
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "diff-index", "--quiet", "HEAD", "--"],
            capture_output=True, timeout=5,
        ).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")


def sequence_numbers(time_s: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """Sample indices of ``time_s`` on the grid ``time_s[0] + k / sample_rate_hz``.

    Time must increase; stamps missing from the grid are gaps. Raises TimeGridError at
    the first stamp that does not increase or is off the grid, or when no step is one
    sample (a wrong sample rate).
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    k = (time_s - time_s[0]) * sample_rate_hz
    seq = np.rint(k)
    steps = np.diff(seq)
    if (bad := np.flatnonzero(np.diff(time_s) <= 0)).size:
        i = int(bad[0]) + 1
        raise TimeGridError(i, f"time_s {float(time_s[i])!r} does not increase (previous {float(time_s[i - 1])!r})")
    if (bad := np.flatnonzero(np.abs(k - seq) > GRID_TOLERANCE)).size:
        i = int(bad[0])
        raise TimeGridError(
            i,
            f"time_s {float(time_s[i])!r} is not on the uniform {sample_rate_hz:g} Hz grid from "
            f"{float(time_s[0])!r} (steps of {1 / sample_rate_hz:g} s)",
        )
    if steps.size and steps.min() != 1:
        step_s = float(np.min(np.diff(time_s)))
        raise TimeGridError(
            1,
            f"time_s steps by {step_s:g} s ({1 / step_s:g} Hz) but the sample rate is "
            f"{sample_rate_hz:g} Hz",
        )
    return seq.astype(np.uint64)


def checked_samples(block: Mapping[str, np.ndarray], names: Sequence[str], copy: bool) -> dict[str, np.ndarray]:
    """The block's channels as equal-length float64 arrays, exactly ``names``.

    NaN is allowed: a value the sensor could not give (its count sat on a rail, see
    daq/adc.py). Infinity is refused, and a missing sample is a gap, never NaN.
    """
    if set(block) != set(names):
        missing, extra = sorted(set(names) - set(block)), sorted(set(block) - set(names))
        raise ValueError(f"block channels differ from the run's: missing {missing}, unexpected {extra}")
    arrays = {name: np.array(block[name], dtype=np.float64, copy=copy or None).reshape(-1) for name in names}
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) != 1:
        raise ValueError(f"block channels have different lengths {sorted(lengths)}: give every channel the same samples")
    for name, values in arrays.items():
        if np.any(np.isinf(values)):
            raise ValueError(f"channel {name!r} holds inf: give finite values, NaN where the sensor was out of range")
    return arrays


def check_header(run_id: str, kind: str, conditions: Mapping[str, object], sample_rate_hz: float) -> None:
    if not run_id:
        raise ValueError("run_id is empty: give every run an id")
    if kind not in RUN_KINDS:
        raise ValueError(f"kind {kind!r} is not one of {', '.join(RUN_KINDS)}")
    if not (sample_rate_hz > 0 and math.isfinite(sample_rate_hz)):
        raise ValueError(f"sample_rate_hz {sample_rate_hz!r} must be a positive number")
    for key in conditions:
        if not isinstance(key, str):
            raise ValueError(f"condition key {key!r} must be a unit-named string such as 'load_ohm'")


def conditions_json(conditions: Mapping[str, object]) -> str:
    try:
        return json.dumps(dict(conditions), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"conditions {dict(conditions)} must be numbers, text, true/false or None "
            f"(None, not NaN, where a condition does not apply): {exc}"
        ) from None


def metadata_json(metadata: Mapping[str, object]) -> str:
    """The campaign's [metadata] table as a JSON object (free, preferably unit-named, keys)."""
    try:
        return json.dumps(dict(metadata), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"metadata {dict(metadata)} must be text, numbers or true/false: {exc}") from None


def fit_message(message: str) -> bytes:
    """UTF-8 bytes of at most MESSAGE_BYTES, cut at a character boundary and marked."""
    data = message.encode()
    if len(data) <= MESSAGE_BYTES:
        return data
    room = MESSAGE_BYTES - len(TRUNCATION_MARK)
    return data[:room].decode(errors="ignore").encode() + TRUNCATION_MARK.encode()



def run_path(path: str | os.PathLike) -> Path:
    path = Path(path)
    if path.suffix != ".h5":
        raise ValueError(f"run file {path} must end in .h5 (the writer adds {PARTIAL_SUFFIX} while writing)")
    return path
