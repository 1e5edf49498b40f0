"""Writing a file whole or not at all: a temporary file beside it, fsync, rename, fsync the folder.

Used by daq/ (run files' companions, exports) and campaign/ (plans, journals, reports), so it
lives at the lowest layer both import. Files come out with the mode an ordinary ``open`` would
give them (0666 less the umask), not mkstemp's private 0600: colleagues on a shared drive must
be able to read a report.
"""

from __future__ import annotations

import json
import math
import os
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
