"""The compiled model's on-disk cache is keyed by the model's sources (model/compiled.py)."""

import os
import subprocess
import sys
from pathlib import Path

from model.compiled import MODEL_DIR, compiled_sources, source_digest


def _tree(root: Path, callee: str) -> Path:
    """A compiled caller whose callee is in another package, and a module compiled code never reads."""
    (root / "components").mkdir(parents=True)
    (root / "compiled.py").write_text("JIT = True\n")
    (root / "caller.py").write_text("from . import compiled\nfrom .components.callee import f\n")
    (root / "components" / "callee.py").write_text(callee)
    (root / "fits.py").write_text("from model.caller import f\n")
    return root


def test_the_digest_follows_the_compiled_sources_contents_not_their_times(tmp_path):
    root = _tree(tmp_path / "model", "def f(x):\n    return x\n")
    before = source_digest(root)
    os.utime(root / "caller.py", (0, 0))
    assert source_digest(root) == before
    (root / "components" / "callee.py").write_text("def f(x):\n    return 2 * x\n")
    assert source_digest(root) != before


def test_an_edit_that_compiled_code_never_reads_keeps_the_cache(tmp_path):
    root = _tree(tmp_path / "model", "def f(x):\n    return x\n")
    before = source_digest(root)
    (root / "fits.py").write_text("from model.caller import f\nSTARTS = 3\n")
    assert source_digest(root) == before


def test_the_models_compiled_sources_are_its_kernels_and_what_they_import():
    names = {p.relative_to(MODEL_DIR).as_posix() for p in compiled_sources(MODEL_DIR)}
    assert {"system.py", "rosenbrock.py", "components/check_valve.py", "parameters.py"} <= names
    assert "diagnosis/fitting.py" not in names and "identification/estimate.py" not in names


def _cache_dir_in_a_fresh_process(root: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = ("import sys, numba; from pathlib import Path; import model.compiled as c; "
            "c._cache_keyed_by_source(Path(sys.argv[1])); print(numba.config.CACHE_DIR)")
    done = subprocess.run([sys.executable, "-c", code, str(root)], env=env, capture_output=True, text=True,
                          check=True)
    return done.stdout.strip()


def test_a_changed_source_gets_a_fresh_cache_and_the_stale_one_is_removed(tmp_path):
    root = _tree(tmp_path / "model", "def f(x):\n    return x\n")
    first = Path(_cache_dir_in_a_fresh_process(root))
    assert first == root / "__pycache__" / "numba" / source_digest(root)
    first.mkdir(parents=True)
    (first / "f-1.py311.nbi").write_bytes(b"compiled from the old callee")
    (root / "components" / "callee.py").write_text("def f(x):\n    return 2 * x\n")
    second = Path(_cache_dir_in_a_fresh_process(root))
    assert second != first and not first.exists()


def test_the_model_compiles_into_the_cache_of_its_own_sources():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    done = subprocess.run([sys.executable, "-c", "import model.system, numba; print(numba.config.CACHE_DIR)"],
                          env=env, capture_output=True, text=True, check=True)
    assert Path(done.stdout.strip()) == MODEL_DIR / "__pycache__" / "numba" / source_digest(MODEL_DIR)
