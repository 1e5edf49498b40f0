"""Reading one run file: header, channels (lazily, by time window), gaps and events (docs/runfile.md)."""

from __future__ import annotations

import bisect
import json
import os
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from daq.runfile.schema import (
    GRID_TOLERANCE,
    PARTIAL_SUFFIX,
    SCHEMA_VERSION,
    ChannelInfo,
    RestWindow,
    RunFileError,
)

if TYPE_CHECKING:
    import pandas as pd


class RunFile:
    """A lightweight handle on one run file: metadata read once, samples on demand.

    Opens the file normally, so a truncated or damaged file raises RunFileError at once.
    Works on a file that is still being written (followed in SWMR read, open_run_file):
    ``state`` and ``n_samples`` are read afresh on each access, and the handle follows
    ``NAME.h5.partial`` to ``NAME.h5`` when the run completes.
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
            self.rig: dict[str, object] = json.loads(attrs.get("rig_json", "{}"))
            """What recorded it: for the simulated rig {"simulated": true, "variant": ..., "seed": ...}."""
            self.conditions: dict[str, object] = json.loads(attrs["conditions_json"])
            self.metadata: dict[str, object] = json.loads(attrs.get("metadata_json", "{}"))
            self.software = {k: str(v) for k, v in h5["software"].attrs.items()}
            self.channel_info = {name: read_channel_info(ds) for name, ds in h5["channels"].items()}
            self.channel_names = tuple(self.channel_info)

    def __repr__(self) -> str:
        return f"RunFile({str(self.path)!r})"

    def condition(self, name: str) -> float | None:
        """A numeric condition (`load_ohm`, `accumulator_l`, ...); None if the run has none,
        or a text one, under that name."""
        value = self.conditions.get(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        return float(value)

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
        import pandas as pd  # on use: a run written or read by channel needs no pandas (0.2 s)

        with self._open() as h5:
            return pd.DataFrame(h5["gaps"][:])

    def events(self) -> pd.DataFrame:
        """One row per event: t_s, utc, source, kind, message, in the order they were logged.

        The rig's events of the settling period are logged after "recording started" (the
        file opens when recording starts); ``t_s`` and ``utc`` give each event's own time,
        on one clock: sort by either for a timeline.
        """
        import pandas as pd

        with self._open() as h5:
            rows = h5["events"][:]
        frame = pd.DataFrame({"t_s": rows["t_s"]})
        for field in ("utc", "source", "kind", "message"):
            frame[field] = [b.decode("utf-8", errors="replace") for b in rows[field]]
        return frame

    def rest(self) -> RestWindow | None:
        """The samples recorded at rest before the motion (/rest), or None: the run has none."""
        with self._open() as h5:
            group = h5.get("rest")
            if group is None:
                return None
            return RestWindow(group["seq"][:], {name: ds[:] for name, ds in group["channels"].items()},
                              float(group.attrs["t0_s"]), self.sample_rate_hz)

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
        """Channels as columns, indexed by time_s, for samples in [start_s, stop_s).

        ``frame.attrs`` carries ``units`` (column, and ``time_s``, to SI unit), ``run_id``,
        ``kind``, ``started_utc``, ``conditions`` and ``metadata``.
        """
        import pandas as pd

        names = list(self.channel_names if names is None else names)
        for name in names:
            self._check_channel(name)
        with self._open() as h5:
            lo, hi = self._index_range(h5, start_s, stop_s)
            time_s = self.t0_s + h5["seq"][lo:hi] / self.sample_rate_hz
            data = {name: h5["channels"][name][lo:hi] for name in names}
        frame = pd.DataFrame(data, index=pd.Index(time_s, name="time_s"))
        frame.attrs.update({
            "units": {"time_s": "s", **{name: self.channel_info[name].unit for name in names}},
            "run_id": self.run_id, "kind": self.kind, "started_utc": self.started_utc,
            "conditions": dict(self.conditions), "metadata": dict(self.metadata),
        })
        return frame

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
        h5 = open_run_file(self.path)
        try:
            yield h5
        except KeyError as exc:
            raise RunFileError(f"{self.path} lacks {exc}: it is not a regen run file, or it is damaged") from exc
        finally:
            h5.close()


def open_run_file(path: Path) -> h5py.File:
    """The file opened for reading: normally, so that a truncated file fails at once.

    Only a ``.h5.partial`` file whose writer is still attached, or was killed, carries
    HDF5's "open for write" flag; that one is followed in SWMR read mode. SWMR skips the
    end-of-file check (a truncated file would then block on its first missing chunk), so
    the size the file says it has is compared with its size on disk here instead.
    """
    try:
        return h5py.File(path, "r")
    except FileNotFoundError:
        raise RunFileError(f"{path} is missing") from None
    except OSError as exc:
        if not (path.name.endswith(PARTIAL_SUFFIX) and "already open for write" in str(exc)):
            raise RunFileError(f"{path} is damaged or not a run file ({_reason(exc)})") from None
    try:
        h5 = h5py.File(path, "r", libver="latest", swmr=True)
    except OSError as exc:
        raise RunFileError(f"{path} is damaged or not a run file ({_reason(exc)})") from None
    expected, actual = h5.id.get_filesize(), path.stat().st_size
    if actual < expected:
        h5.close()
        raise RunFileError(f"{path} is damaged (truncated file: {actual} of {expected} bytes)")
    return h5


def _reason(exc: OSError) -> str:
    """HDF5's reason without its "Unable to synchronously open file" preamble."""
    text = str(exc)
    return text[text.index("(") + 1 : text.rindex(")")] if "(" in text and text.endswith(")") else text


class _LazyColumn:
    """Indexable view of the first ``n`` elements of a 1-D dataset, read one at a time."""

    def __init__(self, ds: h5py.Dataset, n: int):
        self._ds, self._n = ds, n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: int) -> int:
        return int(self._ds[i])



def stored_samples(h5: h5py.File) -> int:
    """Samples present in /seq, /time_s and every channel (they can differ after a kill)."""
    lengths = [h5["seq"].shape[0], *(ds.shape[0] for ds in h5["channels"].values())]
    if "time_s" in h5:  # absent from files written before regen stored the time axis
        lengths.append(h5["time_s"].shape[0])
    return min(lengths)


def read_channel_info(ds: h5py.Dataset) -> ChannelInfo:
    a = ds.attrs
    return ChannelInfo(
        ds.name.rsplit("/", 1)[-1], str(a["unit"]), str(a["description"]), float(a["gain"]),
        float(a["offset"]), int(a["adc_bits"]), float(a["range_low"]), float(a["range_high"]),
    )
