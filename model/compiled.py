"""The one compilation setting for the model's numerics.

numba, cached on disk (the first run of a fresh checkout compiles for ~15 s, later runs
load the cache). error_model="numpy" lets divisions follow IEEE (inf/nan) instead of
raising, which removes a branch from every division in the right-hand side.

The cache is kept in a directory named by a digest of the compiled sources
(model/__pycache__/numba/<digest>), not numba's default beside each file. numba decides
whether a cached function is fresh from its own file's time stamp alone, so a caller whose
callee changed in another file (the channel kernel and the sums it inlines, the stepper
and the right-hand side) would load code compiled from the old callee: a `git pull` that
touches one file could silently run old physics. A changed source now means a fresh cache;
the stale directories are removed. Setting NUMBA_CACHE_DIR overrides all this.

The compiled sources are the modules that import this one and every model module they
import, followed through the import statements (a compiled function reads its globals
from those). An edit elsewhere in model/ (the fits, identification, the watch) leaves
the cache as it is, so a long job's worker processes do not recompile under it.
"""

import hashlib
import os
import re
import shutil
from pathlib import Path

import numba

MODEL_DIR = Path(__file__).resolve().parent


def _module_name(root: Path, path: Path) -> str:
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _package(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


_FROM_IMPORT = re.compile(r"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w., \t]+)", re.M)


def _imported_modules(package: str, source: str, known: set[str]) -> set[str]:
    """The modules among known that a module's import statements name (relative ones read
    from its package). Read by pattern, not parsed: a line in a docstring that reads like an
    import adds a file to the digest, which only costs a recompile."""
    named: set[str] = set()
    for module, names in _FROM_IMPORT.findall(source):
        level = len(module) - len(module.lstrip("."))
        parts = package.split(".")
        base = ".".join([*parts[: len(parts) - level + 1], module.lstrip(".")] if level else [module]).strip(".")
        named.add(base)
        named.update(f"{base}.{name.split()[0]}" for name in names.strip("()").replace("\n", " ").split(",")
                     if name.strip())
    for modules in _IMPORT.findall(source):
        named.update(name.split()[0] for name in modules.split(",") if name.strip())
    return named & known


def compiled_sources(root: Path) -> list[Path]:
    """The files whose contents compiled code depends on: the modules importing this one,
    and every module under root that they import, directly or not."""
    paths = {_module_name(root, p): p for p in root.rglob("*.py") if "__pycache__" not in p.parts}
    imports = {name: _imported_modules(_package(name, p), p.read_text(), set(paths)) for name, p in paths.items()}
    this = _module_name(root, root / Path(__file__).name)
    pending = [name for name, named in imports.items() if this in named or name == this]
    reached: set[str] = set()
    while pending:
        name = pending.pop()
        if name not in reached:
            reached.add(name)
            pending.extend(imports[name])
    return sorted(paths[name] for name in reached)


def source_digest(root: Path) -> str:
    """A digest of the compiled sources under root: their paths and contents (not their times)."""
    digest = hashlib.sha256()
    for path in compiled_sources(root):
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
