"""One HDF5 file per run: the crash-safe writer and the reader.

The schema, and how gaps, incomplete runs and files being written look to a reader, is
documented in docs/runfile.md. In short:

- A run is written as ``NAME.h5.partial`` in HDF5 SWMR mode (single writer, many
  readers), so a reader can open it while it grows and a writer killed at any moment
  leaves a consistent file. A run closed as complete is renamed to ``NAME.h5``; any
  ``.h5.partial`` file is a run that did not complete.
- Samples carry a sequence number (``/seq``). Missing samples are absent from the file
  and listed in ``/gaps``; nothing is ever interpolated.
- Buffered samples reach the file (flushed and fsynced) at least every
  ``flush_interval_s`` (0.5 s), from a background thread, whether or not more data come.
"""

from __future__ import annotations

import bisect
import json
import math
import os
import platform
import subprocess
import threading
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from daq.channels import ADC_BITS, CHANNEL_BY_NAME, CHANNEL_NAMES

SCHEMA_VERSION = 1
RUN_KINDS = ("sine", "road", "open_circuit", "offline_generator", "displacement")
"""The experiment kinds of the model API (docs/DESIGN.md)."""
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


class RunFileError(OSError):
    """A file that is not a readable regen run file."""


class TimeGridError(ValueError):
    """Time stamps that are not on a uniform sample grid; ``index`` is the first bad one."""

    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index = index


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
    return moment.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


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


class RunWriter:
    """Streams one run into ``NAME.h5.partial``; ``close(complete=True)`` renames it.

    ``started_utc`` is when sample 0 was taken (None: unknown); ``t0_s`` its run time.

    ``append`` buffers blocks in memory; the buffer goes to the file when it holds
    ``chunk_samples`` samples and, from a background thread, at least every
    ``flush_interval_s`` (then flushed and fsynced). Blocks carry consecutive sequence
    numbers; a jump is recorded as a gap. Samples already written are never changed.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        run_id: str,
        campaign_id: str,
        kind: str,
        conditions: Mapping[str, object],
        sample_rate_hz: float,
        started_utc: datetime | None,
        channels: Sequence[ChannelInfo] | None = None,
        t0_s: float = 0.0,
        parameters_toml: str | None = None,
        campaign_toml: str | None = None,
        notes: str | None = None,
        flush_interval_s: float = 0.5,
        chunk_samples: int = 10_000,
    ):
        self.path = _run_path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        for existing in (self.path, self.partial_path):
            if existing.exists():
                raise FileExistsError(
                    f"{existing} already exists: recorded runs are never overwritten; "
                    "give this run another run id or move the old file away"
                )
        _check_header(run_id, kind, conditions, sample_rate_hz)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.sample_rate_hz = float(sample_rate_hz)
        self.t0_s = float(t0_s)
        self._infos = tuple(channels) if channels else tuple(map(ChannelInfo.nominal, CHANNEL_NAMES))
        self._names = tuple(info.name for info in self._infos)
        self._chunk_samples = chunk_samples
        header = {
            "schema_version": SCHEMA_VERSION,
            "run_id": run_id,
            "campaign_id": campaign_id,
            "kind": kind,
            "sample_rate_hz": self.sample_rate_hz,
            "t0_s": self.t0_s,
            **({"started_utc": utc_iso(started_utc)} if started_utc is not None else {}),
            "conditions_json": _conditions_json(conditions),
            **({"notes": notes} if notes is not None else {}),
        }
        snapshots = {"parameters_toml": parameters_toml, "campaign_toml": campaign_toml}
        self._h5 = _create_swmr_file(self.partial_path, header, self._infos, snapshots, chunk_samples)
        self._fd = os.open(self.partial_path, os.O_RDONLY)
        self._lock = threading.Lock()
        self._pending: list[tuple[int, dict[str, np.ndarray]]] = []
        self._pending_samples = 0
        self._next_seq = 0
        self._dirty = False
        self._closed = False
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._log("run", "recording started", self.t0_s)
        self._flush()
        self._flusher = threading.Thread(
            target=self._flush_periodically, args=(flush_interval_s,), daemon=True,
            name=f"RunWriter flush {run_id}",
        )
        self._flusher.start()

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._closed:
            self.close(complete=exc is None, reason=None if exc is None else repr(exc))

    @property
    def next_seq(self) -> int:
        """The sequence number the next appended sample gets by default."""
        return self._next_seq

    def append(self, block: Mapping[str, np.ndarray], first_seq: int | None = None) -> None:
        """Add samples of every channel; ``first_seq`` beyond ``next_seq`` records a gap."""
        arrays = checked_samples(block, self._names, copy=True)
        n = len(next(iter(arrays.values())))
        with self._lock:
            self._check_open()
            start = self._next_seq if first_seq is None else int(first_seq)
            if start < self._next_seq:
                raise ValueError(
                    f"block starts at sequence {start} but {self._next_seq} is the next new "
                    "one: sequence numbers must increase (recorded samples are never replaced)"
                )
            if n == 0:
                return
            if start > self._next_seq:
                self._record_gap(self._next_seq, start - self._next_seq, None)
            self._pending.append((start, arrays))
            self._pending_samples += n
            self._next_seq = start + n
            if self._pending_samples >= self._chunk_samples:
                self._write_pending()

    def gap(self, first_missing_seq: int, count: int, t_s: float | None = None) -> None:
        """Record ``count`` missing samples from ``next_seq`` on (``t_s`` defaults to theirs)."""
        with self._lock:
            self._check_open()
            if first_missing_seq != self._next_seq or count < 1:
                raise ValueError(
                    f"gap({first_missing_seq}, {count}) does not start at the next sequence "
                    f"number {self._next_seq} or is empty: call gap() before appending the "
                    "samples after it, or pass first_seq to append() and the gap is recorded"
                )
            self._record_gap(first_missing_seq, count, t_s)
            self._next_seq += count

    def event(self, kind: str, message: str, t_s: float, source: str = "host") -> None:
        """Log an event at run time ``t_s``: kind is a short name (command, state, fault...)."""
        for field, value, size in (("kind", kind, EVENT_KIND_BYTES), ("source", source, 16)):
            if not (value.isascii() and value.isidentifier() and len(value) <= size):
                raise ValueError(f"event {field} {value!r} must be a short name such as 'fault' (at most {size} letters, digits or _)")
        with self._lock:
            self._check_open()
            self._log(kind, message, t_s, source)

    def flush(self) -> None:
        """Write buffered samples, flush and fsync now."""
        with self._lock:
            self._check_open()
            self._write_pending()
            self._flush()

    def close(self, complete: bool, reason: str | None = None) -> Path:
        """End the run; a complete one is renamed to its final name. Returns the file's path."""
        with self._lock:
            self._check_open()
            self._closed = True
        self._stop.set()
        self._flusher.join()
        state = "complete" if complete else "aborted"
        end_t_s = self.t0_s + self._next_seq / self.sample_rate_hz
        self._log("run", state + (f": {reason}" if reason else ""), end_t_s)
        self._write_pending()
        self._h5["end_reason"][()] = _fit_message(reason or "")
        self._flush()
        self._h5["state"][()] = state.encode()
        self._flush()
        self._h5.close()
        os.close(self._fd)
        if not complete:
            return self.partial_path
        os.rename(self.partial_path, self.path)
        _fsync_dir(self.path.parent)
        return self.path

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"run {self.path.name} is closed")
        if self._error is not None:
            raise RuntimeError(f"writing {self.partial_path} failed in the flush thread") from self._error

    def _log(self, kind: str, message: str, t_s: float, source: str = "recorder") -> None:
        utc = utc_iso(datetime.now(timezone.utc)).encode()
        row = (float(t_s), utc, source.encode(), kind.encode(), _fit_message(message))
        _append_rows(self._h5["events"], np.array([row], dtype=EVENT_DTYPE))
        self._dirty = True

    def _record_gap(self, first_missing_seq: int, count: int, t_s: float | None) -> None:
        t_s = self.t0_s + first_missing_seq / self.sample_rate_hz if t_s is None else float(t_s)
        _append_rows(self._h5["gaps"], np.array([(first_missing_seq, count, t_s)], dtype=GAP_DTYPE))
        self._log("gap", f"{count} samples missing from sequence {first_missing_seq}", t_s)

    def _write_pending(self) -> None:
        """Move the buffer into the datasets; /seq grows last."""
        if not self._pending:
            return
        seq = np.concatenate([np.arange(s, s + len(a[self._names[0]]), dtype=np.uint64) for s, a in self._pending])
        for name in self._names:
            _append_rows(self._h5["channels"][name], np.concatenate([a[name] for _, a in self._pending]))
        _append_rows(self._h5["seq"], seq)
        self._pending.clear()
        self._pending_samples = 0
        self._dirty = True

    def _flush(self) -> None:
        self._h5.flush()
        os.fsync(self._fd)
        self._dirty = False

    def _flush_periodically(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            with self._lock:
                if self._closed:
                    return
                try:
                    self._write_pending()
                    if self._dirty:
                        self._flush()
                except Exception as exc:  # reported by the next call of the writer
                    self._error = exc
                    return


def write_run(
    path: str | os.PathLike,
    time_s: np.ndarray,
    channels: Mapping[str, np.ndarray],
    conditions: Mapping[str, object],
    *,
    kind: str,
    sample_rate_hz: float,
    run_id: str | None = None,
    campaign_id: str = "",
    started_utc: datetime | None = None,
    channel_info: Sequence[ChannelInfo] | None = None,
    parameters_toml: str | None = None,
    campaign_toml: str | None = None,
    notes: str | None = None,
) -> Path:
    """Write a whole run (simulated or imported) in the run-file format; returns its path.

    ``time_s`` lies on the uniform grid of ``sample_rate_hz`` (holes become gaps).
    ``channels`` are contract channels (daq/channels.py) unless ``channel_info``
    describes them; without it they are recorded as uncalibrated (not from the ADC).
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    if time_s.size == 0:
        raise ValueError("time_s is empty: a run has at least one sample")
    seq = sequence_numbers(time_s, sample_rate_hz)
    unknown = sorted(set(channels) - set(CHANNEL_NAMES))
    if channel_info is None and unknown:
        raise ValueError(
            f"channels {unknown} are not in daq/channels.py: pass only measured channels "
            "or describe them with channel_info"
        )
    infos = channel_info or [ChannelInfo.uncalibrated(n) for n in CHANNEL_NAMES if n in channels]
    names = [info.name for info in infos]
    arrays = checked_samples(channels, names, copy=False)
    if len(arrays[names[0]]) != len(time_s):
        raise ValueError(f"channels have {len(arrays[names[0]])} samples but time_s has {len(time_s)}")
    starts = np.flatnonzero(np.diff(seq) != 1) + 1
    with RunWriter(
        path, run_id=run_id or _run_path(path).stem, campaign_id=campaign_id, kind=kind,
        conditions=conditions, sample_rate_hz=sample_rate_hz, channels=infos,
        started_utc=started_utc, t0_s=float(time_s[0]),
        parameters_toml=parameters_toml, campaign_toml=campaign_toml, notes=notes,
        chunk_samples=max(1, min(len(time_s), 100_000)),
    ) as writer:
        for lo, hi in zip(np.r_[0, starts], np.r_[starts, len(seq)]):
            writer.append({name: values[lo:hi] for name, values in arrays.items()}, int(seq[lo]))
    return writer.path


class RunFile:
    """A lightweight handle on one run file: metadata read once, samples on demand.

    Works on a file that is still being written (SWMR read): ``state`` and ``n_samples``
    are read afresh on each access, and the handle follows ``NAME.h5.partial`` to
    ``NAME.h5`` when the run completes.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        with self._open() as h5:
            attrs = h5.attrs
            if attrs.get("schema_version") != SCHEMA_VERSION:
                raise RunFileError(f"{self.path} has no regen schema_version {SCHEMA_VERSION}: it is not a regen run file")
            self.run_id: str = attrs["run_id"]
            self.campaign_id: str = attrs["campaign_id"]
            self.kind: str = attrs["kind"]
            self.sample_rate_hz = float(attrs["sample_rate_hz"])
            self.t0_s = float(attrs["t0_s"])
            self.started_utc: str | None = attrs.get("started_utc")
            self.notes: str | None = attrs.get("notes")
            self.conditions: dict[str, object] = json.loads(attrs["conditions_json"])
            self.software = {k: str(v) for k, v in h5["software"].attrs.items()}
            self.channel_info = {name: _read_channel_info(ds) for name, ds in h5["channels"].items()}
            self.channel_names = tuple(self.channel_info)

    def __repr__(self) -> str:
        return f"RunFile({str(self.path)!r})"

    @property
    def state(self) -> str:
        """complete, aborted or incomplete (never closed: killed, or still being written)."""
        with self._open() as h5:
            state = h5["state"][()].decode()
        if state == "complete" and self.path.name.endswith(PARTIAL_SUFFIX):
            return "incomplete"  # killed between closing and the rename
        return state

    @property
    def end_reason(self) -> str:
        with self._open() as h5:
            return h5["end_reason"][()].decode()

    @property
    def n_samples(self) -> int:
        with self._open() as h5:
            return _n_samples(h5)

    @property
    def duration_s(self) -> float:
        """Time from the first to one period past the last recorded sample's sequence."""
        with self._open() as h5:
            n = _n_samples(h5)
            return 0.0 if n == 0 else (int(h5["seq"][n - 1]) + 1) / self.sample_rate_hz

    @property
    def parameters_toml(self) -> str | None:
        return self._snapshot("parameters_toml")

    @property
    def campaign_toml(self) -> str | None:
        return self._snapshot("campaign_toml")

    def gaps(self) -> pd.DataFrame:
        """One row per gap: first_missing_seq, count, t_s."""
        with self._open() as h5:
            return pd.DataFrame(h5["gaps"][:])

    def events(self) -> pd.DataFrame:
        """One row per event: t_s, utc, source, kind, message."""
        with self._open() as h5:
            rows = h5["events"][:]
        frame = pd.DataFrame({"t_s": rows["t_s"]})
        for field in ("utc", "source", "kind", "message"):
            frame[field] = [b.decode("utf-8", errors="replace") for b in rows[field]]
        return frame

    def seq(self, start_s: float | None = None, stop_s: float | None = None) -> np.ndarray:
        """Sequence numbers of the recorded samples in [start_s, stop_s)."""
        with self._open() as h5:
            lo, hi = self._index_range(h5, start_s, stop_s)
            return h5["seq"][lo:hi]

    def time_s(self, start_s: float | None = None, stop_s: float | None = None) -> np.ndarray:
        """Time of each recorded sample in [start_s, stop_s): t0_s + seq / sample_rate_hz."""
        return self.t0_s + self.seq(start_s, stop_s) / self.sample_rate_hz

    def channel(self, name: str, start_s: float | None = None, stop_s: float | None = None) -> np.ndarray:
        """One channel's recorded samples in [start_s, stop_s), read from the file now."""
        self._check_channel(name)
        with self._open() as h5:
            lo, hi = self._index_range(h5, start_s, stop_s)
            return h5["channels"][name][lo:hi]

    def frame(
        self, names: Sequence[str] | None = None, start_s: float | None = None, stop_s: float | None = None
    ) -> pd.DataFrame:
        """Channels as columns, indexed by time_s, for samples in [start_s, stop_s)."""
        names = list(self.channel_names if names is None else names)
        for name in names:
            self._check_channel(name)
        with self._open() as h5:
            lo, hi = self._index_range(h5, start_s, stop_s)
            time_s = self.t0_s + h5["seq"][lo:hi] / self.sample_rate_hz
            data = {name: h5["channels"][name][lo:hi] for name in names}
        return pd.DataFrame(data, index=pd.Index(time_s, name="time_s"))

    def _check_channel(self, name: str) -> None:
        if name not in self.channel_info:
            raise KeyError(f"run {self.run_id} has no channel {name!r}; it has {', '.join(self.channel_names)}")

    def _index_range(self, h5: h5py.File, start_s: float | None, stop_s: float | None) -> tuple[int, int]:
        n = _n_samples(h5)
        seq = _LazyColumn(h5["seq"], n)
        lo = 0 if start_s is None else bisect.bisect_left(seq, self._seq_at(start_s))
        hi = n if stop_s is None else bisect.bisect_left(seq, self._seq_at(stop_s))
        return lo, max(lo, hi)

    def _seq_at(self, t_s: float) -> float:
        return (t_s - self.t0_s) * self.sample_rate_hz - GRID_TOLERANCE

    def _snapshot(self, name: str) -> str | None:
        with self._open() as h5:
            ds = h5["snapshots"].get(name)
            return None if ds is None else ds.asstr()[()]

    @contextmanager
    def _open(self):
        if not self.path.exists() and self.path.name.endswith(PARTIAL_SUFFIX):
            completed = self.path.with_name(self.path.name[: -len(PARTIAL_SUFFIX)])
            if completed.exists():
                self.path = completed
        try:
            h5 = h5py.File(self.path, "r", libver="latest", swmr=True)
        except OSError as exc:
            raise RunFileError(f"{self.path} cannot be read as a regen run file: {exc}") from exc
        try:
            yield h5
        except KeyError as exc:
            raise RunFileError(f"{self.path} lacks {exc}: it is not a regen run file") from exc
        finally:
            h5.close()


class _LazyColumn:
    """Indexable view of the first ``n`` elements of a 1-D dataset, read one at a time."""

    def __init__(self, ds: h5py.Dataset, n: int):
        self._ds, self._n = ds, n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: int) -> int:
        return int(self._ds[i])


def _run_path(path: str | os.PathLike) -> Path:
    path = Path(path)
    if path.suffix != ".h5":
        raise ValueError(f"run file {path} must end in .h5 (the writer adds {PARTIAL_SUFFIX} while writing)")
    return path


def _check_header(run_id: str, kind: str, conditions: Mapping[str, object], sample_rate_hz: float) -> None:
    if not run_id:
        raise ValueError("run_id is empty: give every run an id")
    if kind not in RUN_KINDS:
        raise ValueError(f"kind {kind!r} is not one of {', '.join(RUN_KINDS)}")
    if not (sample_rate_hz > 0 and math.isfinite(sample_rate_hz)):
        raise ValueError(f"sample_rate_hz {sample_rate_hz!r} must be a positive number")
    for key in conditions:
        if not isinstance(key, str):
            raise ValueError(f"condition key {key!r} must be a unit-named string such as 'load_ohm'")


def _conditions_json(conditions: Mapping[str, object]) -> str:
    try:
        return json.dumps(dict(conditions), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"conditions {dict(conditions)} must be numbers, text, true/false or None "
            f"(None, not NaN, where a condition does not apply): {exc}"
        ) from None


def _create_swmr_file(path, header, infos, snapshots, chunk_samples) -> h5py.File:
    """Lay out every group and dataset, then start SWMR writing; appear as ``path`` only then."""
    creating = path.with_name("." + path.name + ".creating")
    h5 = h5py.File(creating, "w", libver="latest")
    h5.attrs.update(header)
    h5.create_group("software").attrs.update(software_versions())
    h5.create_dataset("state", data=np.bytes_(b"incomplete"), dtype="S16")
    h5.create_dataset("end_reason", data=np.bytes_(b""), dtype=f"S{MESSAGE_BYTES}")
    h5.create_dataset("seq", shape=(0,), maxshape=(None,), chunks=(chunk_samples,), dtype="<u8")
    group = h5.create_group("channels", track_order=True)
    for info in infos:
        ds = group.create_dataset(info.name, shape=(0,), maxshape=(None,), chunks=(chunk_samples,), dtype="<f8")
        ds.attrs.update({k: v for k, v in vars(info).items() if k != "name"})
        ds.attrs["quantisation_step"] = info.quantisation_step
    h5.create_dataset("gaps", shape=(0,), maxshape=(None,), chunks=(256,), dtype=GAP_DTYPE)
    h5.create_dataset("events", shape=(0,), maxshape=(None,), chunks=(64,), dtype=EVENT_DTYPE)
    group = h5.create_group("snapshots")
    for name, text in snapshots.items():
        if text is not None:
            group.create_dataset(name, data=text, dtype=h5py.string_dtype())
    h5.swmr_mode = True
    h5.flush()
    os.link(creating, path)  # fails rather than replace a file that appeared meanwhile
    os.unlink(creating)
    return h5


def _append_rows(ds: h5py.Dataset, rows: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize((n + len(rows),))
    ds[n:] = rows


def _n_samples(h5: h5py.File) -> int:
    """Samples present in /seq and every channel (they can differ after a kill)."""
    return min([h5["seq"].shape[0], *(ds.shape[0] for ds in h5["channels"].values())])


def _read_channel_info(ds: h5py.Dataset) -> ChannelInfo:
    a = ds.attrs
    return ChannelInfo(
        ds.name.rsplit("/", 1)[-1], str(a["unit"]), str(a["description"]), float(a["gain"]),
        float(a["offset"]), int(a["adc_bits"]), float(a["range_low"]), float(a["range_high"]),
    )


def _fit_message(message: str) -> bytes:
    """UTF-8 bytes of at most MESSAGE_BYTES, cut at a character boundary and marked."""
    data = message.encode()
    if len(data) <= MESSAGE_BYTES:
        return data
    room = MESSAGE_BYTES - len(TRUNCATION_MARK)
    return data[:room].decode(errors="ignore").encode() + TRUNCATION_MARK.encode()


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
