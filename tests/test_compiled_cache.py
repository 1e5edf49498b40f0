"""The compiled model's on-disk cache is keyed by the model's sources (model/compiled.py)."""

import os
import subprocess
import sys
from pathlib import Path

from model.compiled import MODEL_DIR, source_digest


def _tree(root: Path, callee: str) -> Path:
    (root / "components").mkdir(parents=True)
    (root / "caller.py").write_text("from .components.callee import f\n")
    (root / "components" / "callee.py").write_text(callee)
    return root


def test_the_digest_follows_every_files_contents_not_its_time(tmp_path):
    root = _tree(tmp_path / "model", "def f(x):\n    return x\n")
    before = source_digest(root)
    os.utime(root / "caller.py", (0, 0))
    assert source_digest(root) == before
    (root / "components" / "callee.py").write_text("def f(x):\n    return 2 * x\n")
    assert source_digest(root) != before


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
