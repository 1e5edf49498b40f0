"""Parameter sets: the default file, user files, overrides and their errors."""

from __future__ import annotations

from dataclasses import replace

import pytest

from model import ParameterError, load_parameters
from model.parameters import parse_assignment


def test_default_set_has_units_sources_and_marks_what_is_unidentified(params):
    p = params.parameters
    assert p["k_v"].value == 0.9256 and p["k_v"].unit == "V*s/rad"
    assert all(q.source for q in p.values())
    unknown = {n for n, q in p.items() if q.status == "to be identified"}
    assert {"j_t_kg_m2", "eta_v_nominal", "return_gauge_pa"} <= unknown


def test_user_file_overrides_and_round_trips(tmp_path, params):
    f = tmp_path / "mine.toml"
    f.write_text('[j_t_kg_m2]\nvalue = 0.05\nunit = "kg*m2"\nsource = "my rig"\n')
    mine = load_parameters(f)
    assert mine["j_t_kg_m2"] == 0.05 and mine["k_v"] == params["k_v"]
    again = tmp_path / "again.toml"
    again.write_text(mine.to_toml())
    assert load_parameters(again).values() == mine.values()


def test_any_source_text_is_written_as_toml_that_reads_back_equal(tmp_path, params):
    """A source is free text: a newline, quotes and a backslash in it survive the file."""
    source = 'measured on "rig 2"\nby the lab\'s \\\\server, 3\ttimes'
    mine = params.with_values({"j_t_kg_m2": 0.05})
    mine = replace(mine, parameters={**mine.parameters, "j_t_kg_m2": replace(mine.parameters["j_t_kg_m2"], source=source)})
    path = tmp_path / "mine.toml"
    path.write_text(mine.to_toml('identified "here"\nfrom runs 1-3'))
    again = load_parameters(path)
    assert again.parameters == mine.parameters
    assert again.parameters["j_t_kg_m2"].source == source

@pytest.mark.parametrize("text, fragment", [
    ('[j_t_kgm2]\nvalue = 0.05\nunit = "kg*m2"\n', "did you mean 'j_t_kg_m2'"),
    ('[j_t_kg_m2]\nvalue = 0.05\nunit = "g*cm2"\n', "unit 'g*cm2'"),
    ('[j_t_kg_m2]\nvalue = -1.0\nunit = "kg*m2"\n', "out of range"),
    ('[j_t_kg_m2]\nunit = "kg*m2"\n', "missing its 'value'"),
    ('[j_t_kg_m2]\nvalue = "heavy"\nunit = "kg*m2"\n', "not a number"),
    ('j_t_kg_m2 = 0.05\n', "must be a table"),
    ('[j_t_kg_m2\n', "not valid TOML"),
])
def test_bad_files_name_the_field_and_the_fix(tmp_path, text, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=None) as err:
        load_parameters(f)
    assert fragment in str(err.value)
    assert str(f) in str(err.value)


def test_overrides_are_checked():
    assert load_parameters(overrides={"c_v_nm_s_rad": 0.02})["c_v_nm_s_rad"] == 0.02
    with pytest.raises(ParameterError, match="did you mean 'c_v_nm_s_rad'"):
        load_parameters(overrides={"c_v_nm_s": 0.02})
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_assignment("c_v_nm_s_rad")
    assert parse_assignment(" k_v = 0.93 ") == ("k_v", 0.93)
