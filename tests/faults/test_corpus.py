"""Every case of the corpus (tests/faults/corpus.py) through the real CLI: its exit code,
its message, no traceback, no hang, and every recorded byte kept."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.faults.corpus import CASES, ROOT, Case, unmount

TIMEOUT_S = 300


def hashes(folder: Path) -> dict[Path, str]:
    if not folder.exists():
        return {}
    return {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def can_mount() -> bool:
    return os.geteuid() == 0


CASE_PARAMS = [pytest.param(case, id=case.name, marks=[] if case.default else [pytest.mark.slow]) for case in CASES]


@pytest.mark.parametrize("case", CASE_PARAMS)
def test_fault_ends_with_its_code_and_message_and_keeps_the_data(case: Case, tmp_path: Path) -> None:
    if case.needs == "mount" and not can_mount():
        pytest.skip("needs root to mount a small tmpfs (a full or read-only disk)")
    try:
        args = case.build(tmp_path)
        recorded = hashes(tmp_path / "recorded")
        result = subprocess.run([sys.executable, "-m", "campaign.cli", *args], cwd=tmp_path, capture_output=True,
                                text=True, timeout=TIMEOUT_S, env={**os.environ, "PYTHONPATH": str(ROOT), **case.env})
    finally:
        unmount(tmp_path)
    output = result.stderr + result.stdout
    assert result.returncode == case.code, output
    assert "Traceback" not in output or "--debug" in args, output
    for text in case.says:
        assert text in output, output
    if case.code:
        assert result.stderr.startswith("error: ") or "error: " in result.stderr, output
    after = hashes(tmp_path / "recorded")
    assert set(recorded.values()) <= set(after.values()), "a recorded file was lost or changed"
    kept = {path for path in recorded if path.exists()}
    assert all(after[path] == recorded[path] for path in kept), "a recorded file was changed in place"


def test_every_fault_class_has_one_default_case() -> None:
    classes = {case.fault_class for case in CASES}
    defaults = [case.fault_class for case in CASES if case.default]
    assert sorted(defaults) == sorted(classes)
