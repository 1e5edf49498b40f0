"""The three inputs that slipped through (issue 26), in process and on real files: a
parameter file's min or max as text, a CSV whose last line was cut, and a resume where
nothing was recorded. tests/faults/corpus.py runs each through the CLI as well."""

from __future__ import annotations

import hashlib

import pytest

from campaign.execution.folder import nothing_recorded
from daq.interchange import import_runs, unterminated_line
from daq.runfile import RunFile
from model import ParameterError, load_parameters
from tests.faults.corpus import interchange_source

CUT = "time_s,displacement_m\n0,0.001\n0.001,0.002\n0.002,0.00"


@pytest.mark.parametrize("field, text", [("min", '"low"'), ("max", '"high"'), ("min", "true"), ("value", "[1.0]")])
def test_a_numeric_field_as_text_names_the_file_the_parameter_and_the_field(tmp_path, field, text):
    lines = {"value": "value = 0.9", "unit": 'unit = "V*s/rad"', field: f"{field} = {text}"}
    path = tmp_path / "rig.toml"
    path.write_text("[k_v]\n" + "\n".join(lines.values()) + "\n")
    with pytest.raises(ParameterError) as error:
        load_parameters(path)
    message = str(error.value)
    assert message.startswith(f"{path}: k_v's {field} ") and ("not a number" in message or "must be a number" in message)
    assert f"e.g. {field} = 0.5" in message


def test_a_cut_last_line_is_left_out_and_said_and_the_source_is_kept(tmp_path):
    source = interchange_source(tmp_path)
    csv = source / "run1.csv"
    csv.write_text(CUT)
    before = hashlib.sha256(csv.read_bytes()).hexdigest()
    result = import_runs(source, tmp_path / "archive")
    [path] = result.paths
    run = RunFile(path)
    assert run.n_samples == 2 and list(run.channel("displacement_m")) == [0.001, 0.002]
    assert result.left_out == [f"{csv}: line 4 has no line end (a copy cut short?); its row was left out. Check the "
                               "file, or import again with --keep-unterminated-row to keep it"]
    assert "without line 4 of run1.csv" in (run.notes or "")
    assert hashlib.sha256(csv.read_bytes()).hexdigest() == before


def test_the_user_may_keep_the_unterminated_row(tmp_path):
    source = interchange_source(tmp_path)
    (source / "run1.csv").write_text(CUT)
    result = import_runs(source, tmp_path / "archive", keep_unterminated=True)
    assert RunFile(result.paths[0]).n_samples == 3 and result.left_out == []


@pytest.mark.parametrize("text, line", [(CUT, 4), (CUT + "\n", 0), (CUT + "\r\n", 0), ("time_s,p_motor_pa", 0), ("", 0)])
def test_only_a_data_line_without_a_line_end_counts_as_cut(tmp_path, text, line):
    path = tmp_path / "r.csv"
    path.write_text(text, newline="")
    assert unterminated_line(path) == line


def test_nothing_is_recorded_in_a_missing_or_empty_folder_only(tmp_path):
    assert nothing_recorded(tmp_path / "never-made")
    (tmp_path / "empty").mkdir()
    assert nothing_recorded(tmp_path / "empty")
    (tmp_path / "empty" / "plan.json").write_text("{}")
    assert not nothing_recorded(tmp_path / "empty")
