"""Blind check of `regen identify` through the rig's real path: a simulated rig whose
parameters are drawn at random (seeded) and hidden inside it records a campaign over the
virtual CAN FD bus into HDF5; the identification sees only the archive."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from campaign.execution.execute import SimOptions, run_campaign
from daq.adc import step
from daq.channels import CHANNELS
from daq.sim import Realism
from tests.blind_archive import SPREAD, true_parameters

pytestmark = pytest.mark.slow  # about 19 s; test_identify_variants.py recovers a random rig in the default run

CAMPAIGN = Path(__file__).resolve().parent / "campaigns" / "identify.toml"
SEED = 8608
NOISE_COUNTS = 2.0


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    truth = true_parameters(SEED)
    hidden = {name: truth[name] for name in (*SPREAD, "eta_v_nominal")}
    realism = Realism(noise_std={c.name: NOISE_COUNTS * step(c) for c in CHANNELS}, seed=SEED)
    archive = tmp_path_factory.mktemp("rig") / "archive"
    run_campaign(CAMPAIGN, archive, sim_options=SimOptions(hidden_overrides=hidden, realism=realism))
    out = archive.parent / "identified.json"
    proc = subprocess.run([sys.executable, "-m", "campaign.cli", "identify", str(archive),
                           "--out", str(archive.parent / "identified.toml"), "--json", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(out.read_text()), hidden, archive


@pytest.mark.parametrize("name, tolerance", [("k_v", 0.02), ("k_t", 0.02), ("r_in_ohm", 0.02),
                                             ("c_v_nm_s_rad", 0.10), ("j_t_kg_m2", 0.10)])
def test_recovers_the_hidden_parameters(identified, name, tolerance):
    result, hidden, _ = identified
    assert result[name]["value"] == pytest.approx(hidden[name], rel=tolerance)


def test_the_archive_does_not_carry_the_truth(identified):
    _, hidden, archive = identified
    from daq.archive import Archive

    for run in Archive(archive).runs():
        assert f"{hidden['k_v']!r}" not in run.parameters_toml
