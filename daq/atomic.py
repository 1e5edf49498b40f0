"""Writing a file whole or not at all: a temporary file beside it, fsync, rename, fsync the folder.

Used by daq/ (run files' companions, exports) and campaign/ (plans, journals, reports), so it
lives at the lowest layer both import. Files come out with the mode an ordinary ``open`` would
give them (0666 less the umask), not mkstemp's private 0600: colleagues on a shared drive must
be able to read a report.
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Replace `path` with `data`; after a crash the old file or the new one is there, never half."""
    path = Path(path)
    payload = data.encode() if isinstance(data, str) else data
    fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(payload)
            file.flush()
            os.fchmod(file.fileno(), default_file_mode())
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)
    return path


def write_json_atomic(path: str | Path, document: Any) -> Path:
    """`document` as indented JSON, written atomically; numpy scalars become numbers, NaN null."""
    return write_atomic(path, json.dumps(jsonable(document), indent=2) + "\n")


def jsonable(value: Any) -> Any:
    """`value` with numpy scalars and arrays as Python numbers and lists, non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def default_file_mode() -> int:
    """0666 less this process's umask: the mode ``open(path, "w")`` would create."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def fsync_directory(directory: str | Path) -> None:
    """Make a file's creation or rename in `directory` durable."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class NoSpaceLeft(OSError):
    """The disk a file would go to has too little free space; nothing was written."""


RUN_FILE_OVERHEAD = 1.25
"""A run file's size over its raw samples (chunk slack, /seq, metadata), with a margin."""
RUN_FILE_FIXED_BYTES = 2e6
"""Headers, snapshots and events of one run file, with a margin."""


def run_file_bytes(n_samples: float, n_channels: int) -> float:
    """About how large a run file of float64 samples grows (a little more, never less)."""
    return RUN_FILE_OVERHEAD * n_samples * 8 * (n_channels + 1) + RUN_FILE_FIXED_BYTES


def require_free_space(folder: str | Path, needed_bytes: float) -> None:
    """NoSpaceLeft unless the disk that holds (or will hold) `folder` has `needed_bytes` free.

    HDF5 does not survive a full disk gracefully (h5py can die by SIGBUS or SIGSEGV in
    the middle of a write), so writers check first instead of finding out.
    """
    existing = Path(os.path.abspath(folder))
    while not existing.exists():
        existing = existing.parent
    free = shutil.disk_usage(existing).free
    if free < needed_bytes:
        raise NoSpaceLeft(errno.ENOSPC, f"no space left on the archive's disk: {free / 1e6:.1f} MB free at "
                          f"{existing}, about {needed_bytes / 1e6:.1f} MB needed; free some space or write elsewhere")
