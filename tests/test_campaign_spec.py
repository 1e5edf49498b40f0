"""Campaign files: the shipped ones load; bad ones fail naming the field and the fix."""

from __future__ import annotations

from pathlib import Path

import pytest

from campaign.planning.spec import CampaignError, load_campaign
from daq.bus import BusConfig
from daq.hal import RigLimits

ROOT = Path(__file__).resolve().parents[1]
QUICK = (ROOT / "campaigns" / "quick.toml").read_text()

MINIMAL = """
name = "t"
settle_cycles = 2
record_cycles = 2

[[blocks]]
kind = "sweep"
excitations = [{ frequency_hz = 1.0, amplitude_m = 0.025 }]
load_ohm = [20]
accumulator_l = [0.32]
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    return path


def error_for(tmp_path: Path, text: str) -> CampaignError:
    with pytest.raises(CampaignError) as caught:
        load_campaign(write(tmp_path, text))
    return caught.value


def test_shipped_campaigns_load_with_every_block_kind():
    paper = load_campaign(ROOT / "campaigns" / "paper-2016.toml")
    quick = load_campaign(ROOT / "campaigns" / "quick.toml")
    assert [b.kind for b in paper.blocks].count("sweep") == 4
    assert {b.kind for b in quick.blocks} == {"sweep", "open_circuit", "offline_generator"}
    assert paper.limits == RigLimits()
    assert paper.sample_rate_hz == 10_000


def test_table_1_limits_are_the_defaults(tmp_path):
    limits = load_campaign(write(tmp_path, MINIMAL)).limits
    assert (limits.pressure_max_pa, limits.motor_speed_max_rad_s, limits.generator_speed_max_rad_s) == (200e5, 245.0, 215.0)
    assert (limits.current_max_a, limits.velocity_max_m_s, limits.displacement_max_m) == (10.0, 1.9, 0.1)


def test_a_limit_can_be_lowered(tmp_path):
    campaign = load_campaign(write(tmp_path, MINIMAL + "\n[limits]\npressure_max_pa = 150e5\n"))
    assert campaign.limits.pressure_max_pa == 150e5


def test_durations_in_cycles_or_seconds_block_overrides_top(tmp_path):
    text = MINIMAL + """
[[blocks]]
kind = "offline_generator"
drive_speed_rpm = [300]
load_ohm = [20]
settle_s = 1.5
record_s = 3.0
"""
    sweep, offline = load_campaign(write(tmp_path, text)).blocks
    assert sweep.timing.settle.seconds(0.5) == 4.0
    assert offline.timing.record.seconds(None) == 3.0


def test_bus_configuration_is_the_daq_bus_configuration(tmp_path):
    text = MINIMAL + '\n[bus]\ninterface = "socketcan"\nchannel = "can1"\nbitrate = 500000\nfd = true\ndata_bitrate = 8000000\n'
    bus = load_campaign(write(tmp_path, text)).bus
    assert bus == BusConfig(interface="socketcan", channel="can1", fd=True, bitrate=500_000, data_bitrate=8_000_000)
    with pytest.raises(CampaignError, match="needs CAN FD"):
        load_campaign(write(tmp_path, MINIMAL + '\n[bus]\nfd = false\n'))


@pytest.mark.parametrize(
    ("old", "new", "field", "hint"),
    [
        ('name = "t"', 'name = "t"\nsample_rate = 100', "sample_rate", "did you mean 'sample_rate_hz'"),
        ("load_ohm = [20]", "load_ohms = [20]", "blocks[0].load_ohms", "did you mean 'load_ohm'"),
        ('kind = "sweep"', 'kind = "sweeep"', "blocks[0].kind", "did you mean 'sweep'"),
        ("amplitude_m = 0.025", "amplitude = 0.025", "blocks[0].excitations[0].amplitude", "did you mean 'amplitude_m'"),
        ("load_ohm = [20]", "load_ohm = [20, -3]", "blocks[0].load_ohm[1]", "positive"),
        ("load_ohm = [20]", "load_ohm = 20", "blocks[0].load_ohm", "load_ohm = [20]"),
        ("load_ohm = [20]", "load_ohm = [20, 20]", "blocks[0].load_ohm[1]", "repetitions"),
        ("accumulator_l = [0.32]", "accumulator_l = [0.4]", "blocks[0].accumulator_l[0]", "0.16, 0.32, 0.5, 0.75"),
        ("record_cycles = 2", "record_s = 0.5", "blocks[0].record_s", "at least 1 s"),
        ("settle_cycles = 2", "settle_cycles = 2\nsettle_s = 2.0", "settle_s", "keep one of"),
        ("settle_cycles = 2", "", "blocks[0].settle_s", "settle_cycles = 5"),
        ("load_ohm = [20]", "", "blocks[0].load_ohm", "add load_ohm"),
        ('name = "t"', 'name = "t"\nrepetitions = 0', "repetitions", "whole number"),
        ("accumulator_l = [0.32]", "accumulator_l = [0.32]\n[limits]\npressure_max_bar = 2e7", "limits.pressure_max_bar", "did you mean 'pressure_max_pa'"),
    ],
)
def test_bad_field_is_named_with_a_fix(tmp_path, old, new, field, hint):
    assert old in MINIMAL
    error = error_for(tmp_path, MINIMAL.replace(old, new, 1))
    assert error.field == field
    assert hint in str(error)
    assert str(tmp_path / "campaign.toml") in str(error)


def test_offline_runs_cannot_count_cycles(tmp_path):
    text = MINIMAL + '\n[[blocks]]\nkind = "offline_generator"\ndrive_speed_rpm = [300]\nload_ohm = [20]\n'
    error = error_for(tmp_path, text)
    assert error.field == "blocks[1].settle_s"
    assert "no excitation cycle" in error.problem


def test_bus_interface_typo_and_plain_can(tmp_path):
    assert "did you mean 'virtual'" in str(error_for(tmp_path, MINIMAL + '\n[bus]\ninterface = "virtaul"\n'))
    assert error_for(tmp_path, MINIMAL + "\n[bus]\nfd = false\n").field == "bus.fd"


def test_repeated_block_names_are_refused(tmp_path):
    block = MINIMAL[MINIMAL.index("[[blocks]]"):].replace('kind = "sweep"', 'kind = "sweep"\nname = "a"')
    assert error_for(tmp_path, MINIMAL.split("[[blocks]]")[0] + block + block).field == "blocks[1].name"


def test_toml_syntax_and_missing_file(tmp_path):
    assert "not valid TOML" in str(error_for(tmp_path, 'name = "unterminated\n'))
    with pytest.raises(CampaignError, match="no such file"):
        load_campaign(tmp_path / "absent.toml")


def test_cli_plan_prints_the_error_and_exits_2(tmp_path, regen):
    path = write(tmp_path, QUICK.replace("load_ohm = [20, 30, 40]", "load_ohms = [20, 30, 40]"))
    result = regen("plan", str(path), "--json", str(tmp_path / "plan.json"), cwd=ROOT)
    assert result.returncode == 2, result.stderr
    assert "blocks[0].load_ohms: unknown key" in result.stderr
    assert "fix: did you mean 'load_ohm'?" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "plan.json").exists()


def test_cli_plan_missing_file_exits_2(tmp_path, regen):
    result = regen("plan", str(tmp_path / "nope.toml"), cwd=ROOT)
    assert result.returncode == 2
    assert "no such file" in result.stderr


def test_simulated_rig_realism_is_validated(tmp_path):
    campaign = load_campaign(write(tmp_path, MINIMAL + "\n[simulated_rig]\nnoise_counts = 2.5\nframe_loss = 0.01\nseed = 7\n"))
    assert (campaign.simulated_rig.noise_counts, campaign.simulated_rig.frame_loss, campaign.simulated_rig.seed) == (2.5, 0.01, 7)
    assert error_for(tmp_path, MINIMAL + "\n[simulated_rig]\nframe_loss = 1.5\n").field == "simulated_rig.frame_loss"
    assert "noise_counts" in str(error_for(tmp_path, MINIMAL + "\n[simulated_rig]\nnoise = 2\n"))
