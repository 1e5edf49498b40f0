"""The shared words (model/vocabulary.py): written once, agreeing with every table keyed by
them, light to import, and outside numba's cache key."""

from __future__ import annotations

import subprocess
import sys
from typing import get_args

import pytest

from campaign.planning.runs import RUN_ID_PREFIX, RunKind
from campaign.planning.spec import BLOCK_KEYS
from daq.channels import CHANNEL_NAMES, CHANNELS
from model.vocabulary import (
    BLOCK_KINDS,
    CHANNEL_LABELS,
    COMPARED_CHANNELS,
    RUN_KIND_OF_BLOCK,
    RUN_KINDS,
    SINE_KINDS,
    axis_label,
    display_unit,
    shown,
    unit_of,
)
from tests.cli import ROOT


def test_the_tables_keyed_by_a_block_kind_have_every_block_kind():
    assert get_args(RunKind) == BLOCK_KINDS
    assert tuple(BLOCK_KEYS) == tuple(RUN_ID_PREFIX) == BLOCK_KINDS
    assert set(RUN_KIND_OF_BLOCK.values()) <= set(RUN_KINDS) and set(SINE_KINDS) <= set(RUN_KINDS)


def test_every_measured_channel_is_shown_in_a_unit_of_the_si_unit_it_is_recorded_in():
    """The name's ending (the display table) agrees with the channel contract (daq/channels.py)."""
    assert {c.name: unit_of(c.name).si for c in CHANNELS} == {c.name: c.unit for c in CHANNELS}
    assert set(COMPARED_CHANNELS) < set(CHANNEL_NAMES) and set(COMPARED_CHANNELS) <= set(CHANNEL_LABELS)


@pytest.mark.parametrize("name, value_si, text", [
    ("p_motor_pa", 41.2e5, "41.2 bar"),  # _pa, not _a
    ("velocity_m_s", 0.157, "0.157 m/s"),  # _m_s, not _m
    ("displacement_m", 0.025, "25 mm"),
    ("peak_force_extension_n", -2345.0, "-2.35 kN"),
    ("mean_torque_nm", 1.5, "1.5 N·m"),  # _nm, not _n
    ("efficiency", 0.25, "0.25"),
])
def test_a_value_is_shown_in_the_unit_the_longest_ending_of_its_name_gives(name, value_si, text):
    assert shown(name, value_si) == text


def test_a_name_without_a_unit_is_named_in_the_error():
    assert display_unit("efficiency") is None
    with pytest.raises(ValueError, match="efficiency carries no unit"):
        unit_of("efficiency")
    assert axis_label("p_acc_pa") == "line pressure (bar)"


def test_the_vocabulary_is_outside_the_compiled_sources():
    """Editing a word or a label recompiles nothing (model/compiled.py keys the cache)."""
    from model.compiled import MODEL_DIR, compiled_sources

    sources = compiled_sources(MODEL_DIR)
    assert MODEL_DIR / "experiment.py" in sources  # the scan reaches the Python around the kernels
    assert MODEL_DIR / "vocabulary.py" not in sources


def test_reading_a_run_file_loads_neither_the_simulator_nor_numba():
    """daq/ imports the vocabulary, not the model behind it."""
    code = "import sys, daq.runfile; print(sorted(m for m in ('numba', 'model.simulator') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
