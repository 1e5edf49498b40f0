"""Reading one run file: header, channels (lazily, by time window), gaps and events (docs/runfile.md)."""

from __future__ import annotations

import bisect
import json
import os
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from daq.runfile.schema import (
    GRID_TOLERANCE,
    PARTIAL_SUFFIX,
    SCHEMA_VERSION,
    ChannelInfo,
    RunFileError,
)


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
            self.can_traces = tuple(Path(os.path.normpath(self.path.parent / str(name)))
                                    for name in attrs.get("can_traces", ()))
            """The raw CAN trace files holding the run's frames (docs/can-trace.md)."""
            self.conditions: dict[str, object] = json.loads(attrs["conditions_json"])
            self.software = {k: str(v) for k, v in h5["software"].attrs.items()}
            self.channel_info = {name: read_channel_info(ds) for name, ds in h5["channels"].items()}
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
    def can_frames(self) -> dict[str, int] | None:
        """Frames the host read (``received``) and sent (``sent``) during the run; None
        for a run that did not come over CAN (simulated, imported)."""
        with self._open() as h5:
            if "can_frames" not in h5:
                return None
            row = h5["can_frames"][()]
            return {name: int(row[name]) for name in row.dtype.names}

    @property
    def end_reason(self) -> str:
        with self._open() as h5:
            return h5["end_reason"][()].decode()

    @property
    def n_samples(self) -> int:
        with self._open() as h5:
            return stored_samples(h5)

    @property
    def duration_s(self) -> float:
        """Time from the first to one period past the last recorded sample's sequence."""
        with self._open() as h5:
            n = stored_samples(h5)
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
        n = stored_samples(h5)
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



def stored_samples(h5: h5py.File) -> int:
    """Samples present in /seq and every channel (they can differ after a kill)."""
    return min([h5["seq"].shape[0], *(ds.shape[0] for ds in h5["channels"].values())])


def read_channel_info(ds: h5py.Dataset) -> ChannelInfo:
    a = ds.attrs
    return ChannelInfo(
        ds.name.rsplit("/", 1)[-1], str(a["unit"]), str(a["description"]), float(a["gain"]),
        float(a["offset"]), int(a["adc_bits"]), float(a["range_low"]), float(a["range_high"]),
    )
