"""The regen command line as a real subprocess, for the tests (conftest.py's `regen` fixture)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REGEN = [sys.executable, "-m", "campaign.cli"]
"""The command line, for a test that needs the process itself (Popen, signals)."""


def run_regen(*args: str | Path, cwd: Path = ROOT, timeout: float = 600,
              umask: int | None = None) -> subprocess.CompletedProcess[str]:
    """`regen ARGS...` from `cwd` (the repository's root by default; the checkout is on the
    child's path wherever it runs), output captured as text; `umask` for the child (files
    it writes must honour it)."""
    return subprocess.run([*REGEN, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "PYTHONPATH": str(ROOT)},
                          preexec_fn=None if umask is None else (lambda: os.umask(umask)))
