"""Property-based fuzzing of what regen parses: a campaign file and an interchange run
(JSON conditions, CSV samples) either parse or are refused with the parser's own error,
which names a field, file or row; nothing else ever escapes."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from campaign.planning.spec import CampaignError, load_campaign, parse_campaign
from daq.interchange import JSON_KEYS, CsvFormat, InterchangeError, parse_meta

ROOT = Path(__file__).resolve().parents[2]
QUICK = tomllib.loads((ROOT / "campaigns" / "quick.toml").read_text())
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**13), st.floats(allow_nan=True),
                    st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                        st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=8)


def mutated(document: dict, data: st.DataObject) -> dict:
    """`document` with a few keys, at any depth, replaced, dropped or added."""
    result = json.loads(json.dumps(document))
    for _ in range(data.draw(st.integers(1, 4))):
        table = result
        while isinstance(table, dict) and table and data.draw(st.booleans()):
            key = data.draw(st.sampled_from(sorted(table)))
            inner = table[key][0] if isinstance(table[key], list) and table[key] else table[key]
            if not isinstance(inner, dict):
                break
            table = inner
        if not isinstance(table, dict):
            continue
        key = data.draw(st.one_of(st.sampled_from(sorted(table) or ["name"]), st.text(max_size=10)))
        if data.draw(st.booleans()):
            table[key] = data.draw(values)
        else:
            table.pop(key, None)
    return result


@FUZZ
@given(st.data())
def test_a_mutated_campaign_parses_or_names_its_field(data: st.DataObject) -> None:
    document = mutated(QUICK, data)
    try:
        parse_campaign(document)
    except CampaignError as exc:
        assert exc.field and str(exc)


@FUZZ
@given(st.binary(max_size=400))
def test_any_bytes_as_a_campaign_file_parse_or_are_refused(tmp_path_factory, raw: bytes) -> None:
    path = tmp_path_factory.mktemp("campaign") / "c.toml"
    path.write_bytes(raw)
    try:
        load_campaign(path)
    except CampaignError as exc:
        assert str(path) in str(exc)


@FUZZ
@given(st.dictionaries(st.sampled_from(JSON_KEYS) | st.text(max_size=8), scalars, max_size=10))
def test_any_json_conditions_parse_or_name_the_field(raw: dict) -> None:
    try:
        meta = parse_meta(raw, "run.json", "run")
    except InterchangeError as exc:
        assert exc.problems and all(problem.startswith("run.json") for problem in exc.problems)
    else:
        assert meta.sample_rate_hz > 0


cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["", "nan", "x", "1e3"]),
                  st.text(alphabet="0123456789.-e,\"", max_size=6))


@FUZZ
@given(st.lists(st.lists(cells, min_size=1, max_size=4), max_size=6),
       st.lists(st.sampled_from(["time_s", "p_motor_pa", "speed_rad_s", "Force_N", "bogus", ""]), min_size=1,
                max_size=4))
def test_any_csv_reads_or_names_the_row_or_column(tmp_path_factory, rows: list[list[str]], header: list[str]) -> None:
    path = tmp_path_factory.mktemp("csv") / "run.csv"
    path.write_text(",".join(header) + "\n" + "".join(",".join(row) + "\n" for row in rows))
    try:
        time_s, channels = CsvFormat().read(path)
    except InterchangeError as exc:
        assert exc.problems and all(str(path) in problem for problem in exc.problems)
    else:
        assert all(len(values) == len(time_s) for values in channels.values())
