"""Writing one run file: crash-safe, SWMR, flushed and fsynced at least every 0.5 s.

A run is written as ``NAME.h5.partial`` in HDF5 SWMR mode, so a reader can follow it while
it grows and a writer killed at any moment leaves a consistent file. A run closed as complete
is renamed to ``NAME.h5``. Missing samples are absent and listed in ``/gaps``; nothing is
interpolated (docs/runfile.md).
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime, timedelta
from pathlib import Path

import h5py
import numpy as np

from daq.atomic import NoSpaceLeft, fsync_directory, require_free_space
from daq.channels import CHANNEL_NAMES
from daq.runfile.schema import (
    CAN_FRAMES_DTYPE,
    EVENT_DTYPE,
    EVENT_KIND_BYTES,
    GAP_DTYPE,
    MESSAGE_BYTES,
    PARTIAL_SUFFIX,
    SCHEMA_VERSION,
    ChannelInfo,
    RestWindow,
    check_header,
    checked_samples,
    conditions_json,
    fit_message,
    metadata_json,
    run_path,
    sequence_numbers,
    software_versions,
    utc_iso,
)

CLOSE_RESERVE_BYTES = 1_000_000
"""Free space kept for closing a run file (events, state, HDF5 metadata) once the disk fills."""


class RunWriter:
    """Streams one run into ``NAME.h5.partial``; ``close(complete=True)`` renames it.

    ``started_utc`` is when sample 0 was taken (None: unknown); ``t0_s`` its run time.
    With ``started_utc`` known, every event's ``utc`` is the moment of its ``t_s`` on that
    clock (``started_utc + t_s - t0_s``), so the two stamps always agree; without it,
    ``utc`` is when the recorder logged the event. ``metadata`` is the campaign's
    ``[metadata]`` table (operator, DUT serial, oil temperature...), stored as JSON.
    ``over_can``: the samples came over a CAN bus, and ``count_can_frames`` records the
    frames of the run in ``/can_frames``; ``can_traces``: the raw CAN trace files holding
    the run's frames, relative to the run file's folder (docs/can-trace.md).
    ``rest``: the samples recorded at rest before the motion, written whole as /rest.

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
        over_can: bool = False,
        can_traces: Sequence[str] = (),
        rig: Mapping[str, object] | None = None,
        metadata: Mapping[str, object] | None = None,
        rest: RestWindow | None = None,
        flush_interval_s: float = 0.5,
        chunk_samples: int = 10_000,
    ):
        self.path = run_path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        for existing in (self.path, self.partial_path):
            if existing.exists():
                raise FileExistsError(
                    f"{existing} already exists: recorded runs are never overwritten; "
                    "give this run another run id or move the old file away"
                )
        check_header(run_id, kind, conditions, sample_rate_hz)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.sample_rate_hz = float(sample_rate_hz)
        self.t0_s = float(t0_s)
        self._started_utc = started_utc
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
            "conditions_json": conditions_json(conditions),
            **({"notes": notes} if notes is not None else {}),
            **({"can_traces": list(can_traces)} if can_traces else {}),
            **({"rig_json": json.dumps(dict(rig))} if rig is not None else {}),
            **({"metadata_json": metadata_json(metadata)} if metadata else {}),
        }
        snapshots = {"parameters_toml": parameters_toml, "campaign_toml": campaign_toml}
        rest_arrays = None if rest is None else _checked_rest(rest, self._names, self.sample_rate_hz)
        self._h5 = _create_swmr_file(self.partial_path, header, self._infos, snapshots, chunk_samples, over_can,
                                     rest_arrays)
        self._fd = os.open(self.partial_path, os.O_RDONLY)
        self._lock = threading.Lock()
        self._pending: list[tuple[int, dict[str, np.ndarray]]] = []
        self._pending_samples = 0
        self._next_seq = 0
        self._dirty = False
        self._closed = False
        self._error: BaseException | None = None
        self._stop = threading.Event()
        if rest is not None:
            self._log("run", f"rest window: {rest.n_samples} samples at rest before the motion, "
                      f"{rest.duration_s:g} s (/rest)", rest.t0_s)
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

    def count_can_frames(self, received: int, sent: int) -> None:
        """The frames the host read from and sent on the bus during the run (``over_can``)."""
        with self._lock:
            self._check_open()
            if "can_frames" not in self._h5:
                raise ValueError(f"run {self.path.name} was not opened over_can=True: it has no /can_frames")
            self._h5["can_frames"][()] = np.array((received, sent), dtype=CAN_FRAMES_DTYPE)
            self._dirty = True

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
        try:
            self._write_pending()
        except NoSpaceLeft as exc:  # keep what is on disk consistent; the buffer cannot be kept
            lost, self._pending = sum(len(a[self._names[0]]) for _, a in self._pending), []
            self._log("disk_full", f"{lost} buffered samples not written: {exc.strerror}", end_t_s)
        self._log("run", state + (f": {reason}" if reason else ""), end_t_s)
        self._h5["end_reason"][()] = fit_message(reason or "")
        self._flush()
        self._h5["state"][()] = state.encode()
        self._flush()
        self._h5.close()
        os.close(self._fd)
        if not complete:
            return self.partial_path
        os.rename(self.partial_path, self.path)
        fsync_directory(self.path.parent)
        return self.path

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"run {self.path.name} is closed")
        if self._error is not None:
            if isinstance(self._error, OSError):
                raise self._error
            raise RuntimeError(f"writing {self.partial_path} failed in the flush thread") from self._error

    def _log(self, kind: str, message: str, t_s: float, source: str = "recorder") -> None:
        utc = utc_iso(self._utc_of(t_s)).encode()
        row = (float(t_s), utc, source.encode(), kind.encode(), fit_message(message))
        _append_rows(self._h5["events"], np.array([row], dtype=EVENT_DTYPE))
        self._dirty = True

    def _utc_of(self, t_s: float) -> datetime:
        """The wall-clock moment of run time `t_s` (now, if the run's start is unknown)."""
        if self._started_utc is None:
            return datetime.now(UTC)
        return self._started_utc + timedelta(seconds=float(t_s) - self.t0_s)

    def _record_gap(self, first_missing_seq: int, count: int, t_s: float | None) -> None:
        t_s = self.t0_s + first_missing_seq / self.sample_rate_hz if t_s is None else float(t_s)
        _append_rows(self._h5["gaps"], np.array([(first_missing_seq, count, t_s)], dtype=GAP_DTYPE))
        self._log("gap", f"{count} samples missing from sequence {first_missing_seq}", t_s)

    def _write_pending(self) -> None:
        """Move the buffer into the datasets: channels, then /time_s, /seq last."""
        if not self._pending:
            return
        # HDF5 can die by SIGBUS/SIGSEGV on a full disk: refuse first, keeping room to close.
        chunks = max(self._pending_samples, self._chunk_samples)  # HDF5 allocates whole chunks
        require_free_space(self.partial_path.parent, chunks * 8 * (len(self._names) + 1) + CLOSE_RESERVE_BYTES)
        seq = np.concatenate([np.arange(s, s + len(a[self._names[0]]), dtype=np.uint64) for s, a in self._pending])
        for name in self._names:
            _append_rows(self._h5["channels"][name], np.concatenate([a[name] for _, a in self._pending]))
        _append_rows(self._h5["time_s"], self.t0_s + seq / self.sample_rate_hz)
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
    metadata: Mapping[str, object] | None = None,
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
        path, run_id=run_id or run_path(path).stem, campaign_id=campaign_id, kind=kind,
        conditions=conditions, sample_rate_hz=sample_rate_hz, channels=infos,
        started_utc=started_utc, t0_s=float(time_s[0]),
        parameters_toml=parameters_toml, campaign_toml=campaign_toml, notes=notes, metadata=metadata,
        chunk_samples=max(1, min(len(time_s), 100_000)),
    ) as writer:
        for lo, hi in zip(np.r_[0, starts], np.r_[starts, len(seq)]):
            writer.append({name: values[lo:hi] for name, values in arrays.items()}, int(seq[lo]))
    return writer.path


def _checked_rest(rest: RestWindow, names: Sequence[str], sample_rate_hz: float) -> tuple[RestWindow, dict[str, np.ndarray]]:
    """The rest window's channels as the run's, its sequence numbers increasing."""
    if rest.sample_rate_hz != sample_rate_hz:
        raise ValueError(f"the rest window is sampled at {rest.sample_rate_hz:g} Hz but the run at {sample_rate_hz:g} Hz: "
                         "record both at the run's rate")
    arrays = checked_samples(rest.channels, names, copy=False)
    seq = np.asarray(rest.seq, dtype=np.uint64)
    if len(arrays[names[0]]) != seq.size or np.any(np.diff(seq.astype(np.int64)) < 1):
        raise ValueError("the rest window's seq must number each of its samples, increasing")
    return rest, arrays


LIBVER = ("v110", "v110")
"""The HDF5 file format written: that of HDF5 1.10, the oldest with SWMR (docs/runfile.md).
HDF5 1.10 to 2.x, h5dump included, read every object; "latest" under HDF5 2.0 would
write datatype messages that 1.14 and older cannot read."""


def _create_swmr_file(path, header, infos, snapshots, chunk_samples, over_can, rest=None) -> h5py.File:
    """Lay out every group and dataset, then start SWMR writing; appear as ``path`` only then."""
    creating = path.with_name("." + path.name + ".creating")
    h5 = h5py.File(creating, "w", libver=LIBVER)
    h5.attrs.update(header)
    h5.create_group("software").attrs.update(software_versions())
    h5.create_dataset("state", data=np.bytes_(b"incomplete"), dtype="S16")
    h5.create_dataset("end_reason", data=np.bytes_(b""), dtype=f"S{MESSAGE_BYTES}")
    h5.create_dataset("seq", shape=(0,), maxshape=(None,), chunks=(chunk_samples,), dtype="<u8")
    time_s = h5.create_dataset("time_s", shape=(0,), maxshape=(None,), chunks=(chunk_samples,), dtype="<f8")
    time_s.attrs.update({"unit": "s", "description": "run time of each sample: t0_s + seq / sample_rate_hz"})
    time_s.make_scale("time_s")
    group = h5.create_group("channels", track_order=True)
    for info in infos:
        ds = group.create_dataset(info.name, shape=(0,), maxshape=(None,), chunks=(chunk_samples,), dtype="<f8")
        ds.attrs.update({k: v for k, v in vars(info).items() if k != "name"})
        ds.attrs["quantisation_step"] = info.quantisation_step
        ds.dims[0].attach_scale(time_s)
        ds.dims[0].label = "time_s"
    h5.create_dataset("gaps", shape=(0,), maxshape=(None,), chunks=(256,), dtype=GAP_DTYPE)
    h5.create_dataset("events", shape=(0,), maxshape=(None,), chunks=(64,), dtype=EVENT_DTYPE)
    if over_can:
        h5.create_dataset("can_frames", data=np.zeros((), dtype=CAN_FRAMES_DTYPE))
    group = h5.create_group("snapshots")
    for name, text in snapshots.items():
        if text is not None:
            group.create_dataset(name, data=text, dtype=h5py.string_dtype())
    if rest is not None:
        _lay_out_rest(h5, infos, *rest)
    h5.swmr_mode = True
    h5.flush()
    os.link(creating, path)  # fails rather than replace a file that appeared meanwhile
    os.unlink(creating)
    return h5


def _lay_out_rest(h5: h5py.File, infos: Sequence[ChannelInfo], rest: RestWindow,
                  arrays: Mapping[str, np.ndarray]) -> None:
    """/rest, laid out as the run's own samples (seq, a time_s scale, channels with their
    attributes) and written whole before SWMR starts: it ends before the run's sample 0."""
    group = h5.create_group("rest")
    group.attrs.update({"t0_s": float(rest.t0_s), "duration_s": rest.duration_s})
    group.create_dataset("seq", data=np.asarray(rest.seq, dtype=np.uint64))
    time_s = group.create_dataset("time_s", data=rest.time_s(), dtype="<f8")
    time_s.attrs.update({"unit": "s", "description": "run time of each rest sample: t0_s + seq / sample_rate_hz"})
    time_s.make_scale("time_s")
    channels = group.create_group("channels", track_order=True)
    for info in infos:
        ds = channels.create_dataset(info.name, data=arrays[info.name], dtype="<f8")
        ds.attrs.update({k: v for k, v in vars(info).items() if k != "name"})
        ds.attrs["quantisation_step"] = info.quantisation_step
        ds.dims[0].attach_scale(time_s)
        ds.dims[0].label = "time_s"


def _append_rows(ds: h5py.Dataset, rows: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize((n + len(rows),))
    ds[n:] = rows
