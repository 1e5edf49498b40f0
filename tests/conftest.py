"""Shared fixtures: the default parameter set, a few simulated runs computed once, and the
command line as a subprocess."""

from __future__ import annotations

import pytest

from model import Experiment, Sine, load_parameters, simulate
from tests.cli import run_regen


@pytest.fixture(scope="session")
def regen():
    """`regen(*args, cwd=ROOT, timeout=600)`: the CLI in a subprocess -> CompletedProcess."""
    return run_regen


@pytest.fixture(scope="session")
def params():
    return load_parameters()


@pytest.fixture(scope="session")
def sine_run(params):
    """1 Hz / 25 mm / 20 ohm / 0.32 L, long enough to settle (the paper's load study)."""
    return simulate(params, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 12.0))
