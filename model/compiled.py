"""The one compilation setting for the model's numerics.

numba, cached on disk (the first run of a fresh checkout compiles for ~15 s, later runs
load the cache). error_model="numpy" lets divisions follow IEEE (inf/nan) instead of
raising, which removes a branch from every division in the right-hand side.

The cache is kept in a directory named by a digest of every source file of model/
(model/__pycache__/numba/<digest>), not numba's default beside each file. numba decides
whether a cached function is fresh from its own file's time stamp alone, so a caller whose
callee changed in another file (the channel kernel and the sums it inlines, the stepper
and the right-hand side) would load code compiled from the old callee: a `git pull` that
touches one file could silently run old physics. A changed source now means a fresh cache;
the stale directories are removed. Setting NUMBA_CACHE_DIR overrides all this.
"""

import hashlib
import os
import shutil
from pathlib import Path

import numba

MODEL_DIR = Path(__file__).resolve().parent


def source_digest(root: Path) -> str:
    """A digest of every Python file under root: their paths and contents (not their times)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _cache_keyed_by_source(root: Path) -> None:
    """Point numba's on-disk cache at root/__pycache__/numba/<digest>, removing older ones."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    caches = root / "__pycache__" / "numba"
    current = caches / source_digest(root)
    if caches.is_dir():
        for stale in caches.iterdir():
            if stale != current:
                shutil.rmtree(stale, ignore_errors=True)
    numba.config.CACHE_DIR = str(current)  # type: ignore[attr-defined]  # numba.config is read at runtime


_cache_keyed_by_source(MODEL_DIR)

jit = numba.njit(cache=True, error_model="numpy", nogil=True)
"""Compiled code runs without Python's global interpreter lock, so that threads can
integrate several runs at once (model/diagnosis/fitting.py: a fit's training runs)."""

jit_inline = numba.njit(cache=True, error_model="numpy", inline="always", nogil=True)
"""The same, inlined by numba into each compiled caller (its body becomes part of
theirs): for the per-sample channel code, which a real call per sample would hand the
run's ~50 constants every time."""

jit_sums = numba.njit(cache=True, error_model="numpy", fastmath={"reassoc"}, nogil=True)
"""The same, free to reassociate floating-point additions and nothing else (no
assumption that values are finite): for the sums over many samples, which the compiler
then vectorises, several partial sums added at the end (model/window_sums.py). A sum
changes by the order of its additions' round-off."""
