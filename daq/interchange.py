"""Runs in the interchange form, in and out: ``NAME.csv`` (or ``NAME.mf4``) + ``NAME.json``.

The data file holds the samples: a CSV with a header row, ``time_s`` first, then any
contract channels of daq/channels.py (names match case-insensitively); or an ASAM MDF4
file (asammdf) whose master channel is the time and whose other channels are contract
channels. ``time_s`` increases on the uniform grid of ``sample_rate_hz``; time stamps
missing from the grid are recorded as gaps (how ``regen export`` writes a run with gaps),
never interpolated. ``nan`` is a value the sensor could not give; an empty cell is an error.

The JSON holds the run's conditions: ``kind``, ``frequency_hz``, ``amplitude_m``,
``load_ohm`` (always given; null for open circuit), ``accumulator_l``,
``drive_speed_rpm``, ``sample_rate_hz``, and optionally ``run_id`` (default: NAME),
``started_utc``, ``notes``; regen adds ``campaign_id`` and ``conditions_extra`` (other
unit-named conditions) so that an export imports back unchanged. KIND_RULES says which
conditions each kind needs. Runs a sensor stream lost before its first sample are not
expressible here (the first time stamp starts the run).

Import checks every file before it writes any, and writes into a hidden staging folder
first, so a bad file means nothing is imported. Export checks every run against the
same rules before writing, and never overwrites.
"""

from __future__ import annotations

import csv
import difflib
import fcntl
import io
import json
import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeGuard, cast

import numpy as np
import pandas as pd

from daq.archive import Archive, DamagedRun
from daq.atomic import fsync_directory, require_free_space, run_file_bytes
from daq.channels import CHANNEL_BY_NAME, CHANNEL_NAMES
from daq.hal import RigLimits
from daq.plausibility import SENSOR_RANGE_MARGIN, out_of_range
from daq.runfile import (
    PARTIAL_SUFFIX,
    RunFile,
    RunFileError,
    TimeGridError,
    sequence_numbers,
    write_run,
)

if TYPE_CHECKING:
    from asammdf.blocks import mdf_v3, mdf_v4

STANDARD_CONDITIONS = ("frequency_hz", "amplitude_m", "load_ohm", "accumulator_l", "drive_speed_rpm")
OPTIONAL_KEYS = ("run_id", "started_utc", "notes", "campaign_id", "conditions_extra")
JSON_KEYS = ("kind", *STANDARD_CONDITIONS, "sample_rate_hz", *OPTIONAL_KEYS)
RUN_ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
NAN_TEXTS = ["nan", "NaN", "NAN"]
"""How a CSV cell says the sensor gave no value; an empty cell is an error."""


@dataclass(frozen=True)
class KindRule:
    required: tuple[str, ...]
    """Conditions that must be positive numbers."""
    forbidden: tuple[str, ...]
    """Conditions that must be null or absent."""


KIND_RULES = {
    "sine": KindRule(("frequency_hz", "amplitude_m", "accumulator_l"), ("drive_speed_rpm",)),
    "open_circuit": KindRule(("frequency_hz", "amplitude_m", "accumulator_l"), ("load_ohm", "drive_speed_rpm")),
    "offline_generator": KindRule(("drive_speed_rpm",), ("frequency_hz", "amplitude_m")),
    "road": KindRule(("accumulator_l",), ("drive_speed_rpm",)),
    "displacement": KindRule(("accumulator_l",), ("drive_speed_rpm",)),
}


class InterchangeError(ValueError):
    """Files that cannot be imported or runs that cannot be exported; one line per problem."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class RunMeta:
    """A run's JSON, checked: everything but the samples."""

    kind: str
    conditions: dict[str, object]
    sample_rate_hz: float
    run_id: str
    started_utc: datetime | None
    notes: str | None
    campaign_id: str | None


def parse_meta(raw: object, source: str, default_run_id: str) -> RunMeta:
    """Check a run's JSON object; InterchangeError names every bad field and its fix."""
    if not isinstance(raw, dict):
        raise InterchangeError([f"{source}: the file must hold one JSON object {{...}} with the run's conditions"])
    problems = [_unknown_key(source, key) for key in raw if key not in JSON_KEYS]
    kind = raw.get("kind")
    if kind not in KIND_RULES:
        problems.append(f"{source} field 'kind': {kind!r} is not one of {', '.join(KIND_RULES)}")
    elif "load_ohm" not in raw:
        problems.append(f"{source} field 'load_ohm' is missing: give the load in ohm, or null for open circuit")
    else:
        problems += _condition_problems(raw, KIND_RULES[kind], source) or _implausible_conditions(raw, source)
    rate = raw.get("sample_rate_hz")
    if not _positive_number(rate):
        problems.append(f"{source} field 'sample_rate_hz': {rate!r} must be a positive number (samples per second)")
    run_id = raw.get("run_id", default_run_id)
    problems += _id_problems(source, "run_id", run_id)
    if "campaign_id" in raw:
        problems += _id_problems(source, "campaign_id", raw["campaign_id"])
    started, problem = _started_utc(raw.get("started_utc"), source)
    problems += [problem] if problem else []
    notes = raw.get("notes")
    if notes is not None and not isinstance(notes, str):
        problems.append(f"{source} field 'notes': must be text")
    extra = raw.get("conditions_extra", {})
    problems += _extra_problems(extra, source)
    if problems:
        raise InterchangeError(problems)
    conditions = {key: _number_or_none(raw.get(key)) for key in STANDARD_CONDITIONS} | extra
    # Checked above: kind is one of KIND_RULES, rate a positive number.
    return RunMeta(cast(str, kind), conditions, float(cast(float, rate)), run_id, started, notes, raw.get("campaign_id"))


def meta_json(run: RunFile) -> dict[str, object]:
    """The JSON of a recorded run, in the interchange form."""
    extra = {k: v for k, v in run.conditions.items() if k not in STANDARD_CONDITIONS}
    return {
        "kind": run.kind,
        **{key: run.conditions.get(key) for key in STANDARD_CONDITIONS},
        "sample_rate_hz": run.sample_rate_hz,
        "run_id": run.run_id,
        **({"started_utc": run.started_utc} if run.started_utc else {}),
        **({"notes": run.notes} if run.notes is not None else {}),
        **({"campaign_id": run.campaign_id} if run.campaign_id else {}),
        **({"conditions_extra": extra} if extra else {}),
    }


def _unknown_key(source: str, key: str) -> str:
    close = difflib.get_close_matches(key, JSON_KEYS, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"the keys are {', '.join(JSON_KEYS)}"
    return f"{source} field {key!r} is not an interchange key: {hint}"


def _condition_problems(raw: Mapping[str, object], rule: KindRule, source: str) -> list[str]:
    problems = []
    for key in STANDARD_CONDITIONS:
        value = raw.get(key)
        if key in rule.forbidden and value is not None:
            problems.append(f"{source} field {key!r}: a {raw['kind']} run has no {key}; set it to null or remove it")
        elif key in rule.required and value is None:
            problems.append(f"{source} field {key!r} is missing: a {raw['kind']} run needs it (a positive number)")
        elif value is not None and not _positive_number(value):
            problems.append(f"{source} field {key!r}: {value!r} must be a positive number in {key.rsplit('_', 1)[-1]}")
    return problems


ACCUMULATOR_MAX_L = 10.0
"""Larger than any accumulator this rig takes (the paper's are 0.16 and 0.32 L)."""
RPM = 2 * math.pi / 60


def _implausible_conditions(raw: Mapping[str, object], source: str) -> list[str]:
    """Conditions beyond the rig's limits (Table 1, daq/hal.py RigLimits): unit slips, mostly."""
    limits = RigLimits()
    checks = [
        ("amplitude_m", _number_or_none(raw.get("amplitude_m")), "m", limits.displacement_max_m, "the stroke"),
        ("accumulator_l", _number_or_none(raw.get("accumulator_l")), "L", ACCUMULATOR_MAX_L,
         "any accumulator of the rig"),
        ("drive_speed_rpm", _number_or_none(raw.get("drive_speed_rpm")), "rpm",
         limits.generator_speed_max_rad_s / RPM, "the generator's speed limit"),
    ]
    problems = [
        f"{source} field {key!r}: {out_of_range(value, unit, 0.0, high)}; that is beyond {what} "
        f"({high:g} {unit}): give the value in {unit}"
        for key, value, unit, high, what in checks
        if value is not None and value > high
    ]
    frequency, amplitude = _number_or_none(raw.get("frequency_hz")), _number_or_none(raw.get("amplitude_m"))
    if not problems and frequency is not None and amplitude is not None:
        velocity = 2 * math.pi * frequency * amplitude
        if velocity > limits.velocity_max_m_s:
            problems.append(f"{source} fields 'frequency_hz' and 'amplitude_m': {frequency:g} Hz at {amplitude:g} m "
                            f"peaks at {velocity:.3g} m/s, beyond the rig's {limits.velocity_max_m_s:g} m/s; "
                            "check both are in Hz and m")
    return problems


def implausible_samples(channels: Mapping[str, np.ndarray], source: str) -> list[str]:
    """Channels whose samples lie well outside the sensor's range (daq/channels.py): the
    column is in other units (mm, bar), or not the quantity its name says."""
    problems = []
    for name, values in channels.items():
        info = CHANNEL_BY_NAME[name]
        margin = SENSOR_RANGE_MARGIN * (info.high - info.low)
        low, high = info.low - margin, info.high + margin
        bad = np.flatnonzero((values < low) | (values > high))
        if bad.size:
            row = int(bad[np.argmax(np.abs(values[bad]))])
            problems.append(f"{source} row {row + 1}, column {name!r}: "
                            f"{out_of_range(float(values[row]), info.unit, low, high)} (the {name} sensor's range "
                            f"with {SENSOR_RANGE_MARGIN:.0%} margin); give the column in {info.unit}")
    return problems


def _id_problems(source: str, field: str, value: object) -> list[str]:
    if isinstance(value, str) and RUN_ID_PATTERN.fullmatch(value):
        return []
    return [f"{source} field {field!r}: {value!r} must be letters, digits, '.', '_' or '-' (it names files), starting with a letter or digit"]


def _started_utc(value: object, source: str) -> tuple[datetime | None, str | None]:
    if value is None:
        return None, None
    fix = "write ISO 8601 with a timezone, e.g. 2016-03-01T10:15:00Z"
    try:
        moment = datetime.fromisoformat(value) if isinstance(value, str) else None
    except ValueError:
        moment = None
    if moment is None or moment.tzinfo is None:
        return None, f"{source} field 'started_utc': {value!r} is not a UTC time; {fix}"
    return moment.astimezone(UTC), None


def _extra_problems(extra: object, source: str) -> list[str]:
    if not isinstance(extra, dict):
        return [f"{source} field 'conditions_extra': must be an object of unit-named conditions"]
    return [
        f"{source} field 'conditions_extra.{key}': {value!r} must be a number, text, true/false or null"
        for key, value in extra.items()
        if not (value is None or isinstance(value, (str, bool)) or _finite_number(value))
    ]


def _finite_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _positive_number(value: object) -> TypeGuard[int | float]:
    return _finite_number(value) and value > 0


def _number_or_none(value: object) -> float | None:
    """A condition _condition_problems has passed: a number, or None where absent."""
    if value is None:
        return None
    if not _finite_number(value):
        raise TypeError(f"{value!r} is not a number: check the conditions with _condition_problems first")
    return float(value)


def channel_names(raw_names: list[str], source: str) -> list[str]:
    """Contract channel names for a data file's column names (case-insensitive)."""
    names = [name.strip().lower() for name in raw_names]
    problems = []
    for raw, name in zip(raw_names, names):
        if name not in CHANNEL_BY_NAME:
            close = difflib.get_close_matches(name, CHANNEL_NAMES, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"the channels are {', '.join(CHANNEL_NAMES)}"
            problems.append(f"{source}: column {raw!r} is not a channel of daq/channels.py; {hint}")
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{source}: channel {name!r} appears more than once (names match case-insensitively); keep one")
    if not names:
        problems.append(f"{source}: no channel besides time_s; add at least one of {', '.join(CHANNEL_NAMES)}")
    if problems:
        raise InterchangeError(problems)
    return names


class DataFormat(Protocol):
    """One way of writing a run's samples; every format round-trips through import."""

    suffix: str

    def write(self, path: Path, time_s: np.ndarray, channels: Mapping[str, np.ndarray], run: RunFile) -> None: ...

    def read(self, path: Path, *, keep_unterminated: bool = False) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """time_s and contract channels; InterchangeError names the file and row or column.
        keep_unterminated: keep a text file's last line that has no line end (possibly cut
        mid-number by an interrupted copy; left out by default, `unterminated_line`)."""


class CsvFormat:
    suffix = ".csv"

    def write(self, path: Path, time_s: np.ndarray, channels: Mapping[str, np.ndarray], run: RunFile) -> None:
        frame = pd.DataFrame({"time_s": time_s, **channels})
        frame.to_csv(path, index=False, na_rep="nan")

    def read(self, path: Path, *, keep_unterminated: bool = False) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        header = _csv_header(path)
        if not header or header[0].strip().lower() != "time_s":
            first = header[0] if header else ""
            raise InterchangeError([f"{path}: the first column must be time_s (found {first!r}); put the time in seconds first"])
        names = channel_names(header[1:], str(path))
        cut = 0 if keep_unterminated else unterminated_line(path)
        values = _csv_values(path, ["time_s", *names], _without_last_line(path) if cut else path)
        if len(values) == 0:
            raise InterchangeError([f"{path}: no data rows under the header"
                                    + (f" (line {cut}, {UNTERMINATED})" if cut else "")])
        return values[:, 0], {name: values[:, i + 1] for i, name in enumerate(names)}


UNTERMINATED = "which has no line end and may be cut, is left out; --keep-unterminated-row keeps it"


def unterminated_line(path: Path) -> int:
    """The number of a CSV's last line if the file does not end with a line end (a copy
    interrupted mid-row leaves such a line, its last number possibly cut short), else 0.
    A header alone (line 1) does not count: it holds no samples."""
    with open(path, "rb") as file:
        file.seek(0, os.SEEK_END)
        if file.tell() == 0:
            return 0
        file.seek(-1, os.SEEK_END)
        if file.read(1) in b"\r\n":
            return 0
        file.seek(0)
        line = sum(chunk.count(b"\n") for chunk in iter(lambda: file.read(1 << 20), b"")) + 1
    return line if line > 1 else 0


def _csv_header(path: Path) -> list[str]:
    with open(path, newline="", encoding="utf-8-sig") as file:
        return next(csv.reader(file), [])


def _without_last_line(path: Path) -> io.BytesIO:
    data = path.read_bytes()
    return io.BytesIO(data[: data.rfind(b"\n") + 1])


def _csv_values(path: Path, names: list[str], source: Path | io.BytesIO) -> np.ndarray:
    """The numbers under the header in `source` (the file at `path`, or a part of it); an
    error names the first bad cell's row and column."""
    try:
        frame = pd.read_csv(source, dtype=np.float64, keep_default_na=False, na_values=NAN_TEXTS, encoding="utf-8-sig")
    except pd.errors.ParserError as exc:
        raise InterchangeError([f"{path}: {exc}; give every row as many fields as the header"]) from None
    except ValueError:
        if isinstance(source, io.BytesIO):
            source.seek(0)
        raise InterchangeError([_first_bad_cell(path, names, source)]) from None
    values = frame.to_numpy()
    not_finite = np.isinf(values)
    not_finite[:, 0] |= np.isnan(values[:, 0])
    if (bad := np.argwhere(not_finite)).size:
        row, column = bad[0]
        raise InterchangeError([f"{path} row {row + 1} (line {row + 2}), column {names[column]!r}: {values[row, column]} is not a finite number"])
    return values


def _first_bad_cell(path: Path, names: list[str], source: Path | io.BytesIO) -> str:
    text = pd.read_csv(source, dtype=str, keep_default_na=False, encoding="utf-8-sig")
    for column, name in enumerate(names):
        cells = text.iloc[:, column]
        bad = np.flatnonzero(pd.to_numeric(cells, errors="coerce").isna() & ~cells.isin(NAN_TEXTS))
        if bad.size:
            row = int(bad[0])
            return (f"{path} row {row + 1} (line {row + 2}), column {name!r}: {cells.iloc[row]!r} is not a number; "
                    "write a decimal number (nan where the sensor gave no value)")
    return f"{path}: a cell is not a number; write decimal numbers only"


def header_comment(run: RunFile) -> str:
    """The MF4 header comment (HDcomment XML): what the run is, its conditions and the
    campaign's metadata as common properties, each value under its unit-named key."""
    from xml.etree import ElementTree as ET

    root = ET.Element("HDcomment")
    ET.SubElement(root, "TX").text = f"regen run {run.run_id} ({run.kind}) of campaign {run.campaign_id or '-'}"
    common = ET.SubElement(root, "common_properties")
    for name, value in (("run_id", run.run_id), ("campaign_id", run.campaign_id), ("kind", run.kind),
                        ("started_utc", run.started_utc or "")):
        ET.SubElement(common, "e", name=name).text = value
    for tree, values in (("conditions", run.conditions), ("metadata", run.metadata)):
        element = ET.SubElement(common, "tree", name=tree)
        for key, entry in values.items():
            ET.SubElement(element, "e", name=key).text = "null" if entry is None else str(entry)
    return ET.tostring(root, encoding="unicode")


class Mf4Format:
    suffix = ".mf4"

    def write(self, path: Path, time_s: np.ndarray, channels: Mapping[str, np.ndarray], run: RunFile) -> None:
        from asammdf import MDF, Signal

        mdf = MDF(version="4.10")
        if run.started_utc:
            mdf.header.start_time = datetime.fromisoformat(run.started_utc)
        mdf.header.comment = header_comment(run)
        signals = [
            Signal(values, time_s, name=name, unit=run.channel_info[name].unit, comment=run.channel_info[name].description)
            for name, values in channels.items()
        ]
        mdf.append(signals, comment=f"regen run {run.run_id}")
        mdf.save(path, overwrite=False)

    def read(self, path: Path, *, keep_unterminated: bool = False) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        from asammdf import MDF

        try:
            mdf = MDF(path)
        except Exception as exc:  # asammdf raises many types for a file it cannot parse
            raise InterchangeError([f"{path}: not a readable MDF4 file ({exc}); export it again as MDF 4"]) from None
        with mdf:
            groups: Sequence[mdf_v3.Group | mdf_v4.Group] = mdf.groups
            signals = [
                mdf.get(group=g, index=i)
                for g, group in enumerate(groups)
                for i in range(len(group.channels))
                if mdf.masters_db.get(g) != i
            ]
        names = channel_names([s.name for s in signals], str(path))
        time_s = signals[0].timestamps
        for name, signal in zip(names, signals):
            if not np.array_equal(signal.timestamps, time_s):
                raise InterchangeError([f"{path}: channel {name!r} has other time stamps than {names[0]!r}; resample every channel onto one time base"])
        return np.asarray(time_s, dtype=np.float64), {n: np.asarray(s.samples, dtype=np.float64) for n, s in zip(names, signals)}


FORMATS: dict[str, DataFormat] = {"csv": CsvFormat(), "mf4": Mf4Format()}


@dataclass(frozen=True)
class _Source:
    """One run to import: its JSON and its data file."""

    json_path: Path
    data_path: Path
    keep_unterminated: bool = False

    @property
    def format(self) -> DataFormat:
        return next(f for f in FORMATS.values() if f.suffix == self.data_path.suffix.lower())


def _sources(source_dir: Path) -> tuple[list[_Source], list[str]]:
    """Pairs NAME.json + NAME.csv|NAME.mf4 in a folder, and what does not pair."""
    by_stem: dict[str, dict[str, Path]] = {}
    for path in source_dir.iterdir():
        if path.is_file() and path.suffix.lower() in (".json", *(f.suffix for f in FORMATS.values())):
            by_stem.setdefault(path.stem, {})[path.suffix.lower()] = path
    sources, problems = [], []
    for stem, found in sorted(by_stem.items()):
        data = [p for suffix, p in found.items() if suffix != ".json"]
        if ".json" not in found:
            problems.append(f"{data[0]}: no {stem}.json beside it; write one with kind, load_ohm, sample_rate_hz and the conditions")
        elif len(data) != 1:
            what = "no data file" if not data else "both " + " and ".join(p.name for p in data)
            problems.append(f"{found['.json']}: {what} for it; give exactly one of {stem}.csv or {stem}.mf4")
        else:
            sources.append(_Source(found[".json"], data[0]))
    if not sources and not problems:
        problems.append(f"{source_dir}: no runs (NAME.json with NAME.csv or NAME.mf4) in this folder")
    return sources, problems


@dataclass(frozen=True)
class Imported:
    """What an import wrote: the run files, and one sentence per row it left out."""

    paths: list[Path]
    left_out: list[str]


def _load(source: _Source) -> tuple[RunMeta, np.ndarray, dict[str, np.ndarray]]:
    """A run's checked conditions and samples; InterchangeError lists what is wrong. A
    CSV's unterminated last line left out is said in the run's notes."""
    try:
        raw = json.loads(source.json_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InterchangeError([f"{source.json_path} line {exc.lineno} column {exc.colno}: {exc.msg}; fix the JSON syntax"]) from None
    except UnicodeDecodeError as exc:
        raise InterchangeError([_not_utf8(source.json_path, exc)]) from None
    meta = parse_meta(raw, str(source.json_path), source.json_path.stem)
    try:
        time_s, channels = source.format.read(source.data_path, keep_unterminated=source.keep_unterminated)
    except UnicodeDecodeError as exc:
        raise InterchangeError([_not_utf8(source.data_path, exc)]) from None
    if line := _cut_line(source):
        left_out = (f"imported without line {line} of {source.data_path.name}, which has no line end "
                    "(a copy cut short?)")
        meta = replace(meta, notes="; ".join(filter(None, (meta.notes, left_out))))
    if problems := implausible_samples(channels, str(source.data_path)):
        raise InterchangeError(problems)
    try:
        sequence_numbers(time_s, meta.sample_rate_hz)
    except TimeGridError as exc:
        where = f"row {exc.index + 1}" + (f" (line {exc.index + 2})" if source.format.suffix == ".csv" else "")
        raise InterchangeError([f"{source.data_path} {where}: {exc}; fix time_s or sample_rate_hz in {source.json_path.name}"]) from None
    return meta, time_s, channels


def _cut_line(source: _Source) -> int:
    """The number of a CSV's last line left out for want of a line end, or 0."""
    if source.keep_unterminated or source.format.suffix != ".csv":
        return 0
    return unterminated_line(source.data_path)


def _not_utf8(path: Path, exc: UnicodeDecodeError) -> str:
    return f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason}); save it as UTF-8"


def import_runs(source_dir: str | os.PathLike, archive_dir: str | os.PathLike, *,
                keep_unterminated: bool = False) -> Imported:
    """Convert every run of a folder into run files in an archive folder; all or none.

    A run's campaign id is its JSON's campaign_id, else the archive folder's name. A CSV
    whose last line has no line end (possibly cut mid-number) is imported without that
    row, said in `Imported.left_out` and in the run's notes, unless keep_unterminated.
    """
    source_dir, archive_dir = Path(source_dir), Path(archive_dir)
    if not source_dir.is_dir():
        raise InterchangeError([f"{source_dir}: not a folder; give the folder holding NAME.csv + NAME.json runs"])
    sources, problems = _sources(source_dir)
    sources = [replace(s, keep_unterminated=keep_unterminated) for s in sources]
    run_ids: dict[str, Path] = {}
    needed_bytes = 0.0
    for source in sources:
        try:
            meta, time_s, channels = _load(source)
        except InterchangeError as exc:
            problems += exc.problems
            continue
        needed_bytes += run_file_bytes(len(time_s), len(channels))
        problems += _collisions(meta.run_id, source.json_path, run_ids, archive_dir)
        run_ids[meta.run_id] = source.json_path
    if problems:
        raise InterchangeError(problems)
    require_free_space(archive_dir, needed_bytes)
    archive_dir.mkdir(parents=True, exist_ok=True)
    with _staging(archive_dir) as staging:
        staged = [_write_imported(source, staging, archive_dir.resolve().name) for source in sources]
        paths = [_publish(path, archive_dir) for path in staged]
    left_out = [f"{source.data_path}: line {line} has no line end (a copy cut short?); its row was left out. "
                f"Check the file, or import again with --keep-unterminated-row to keep it"
                for source in sources if (line := _cut_line(source))]
    return Imported(paths, left_out)


def _collisions(run_id: str, json_path: Path, seen: dict[str, Path], archive_dir: Path) -> list[str]:
    if run_id in seen:
        return [f"{json_path}: run_id {run_id!r} is also the run of {seen[run_id]}; give one of them another run_id"]
    for existing in (archive_dir / f"{run_id}.h5", archive_dir / f"{run_id}.h5{PARTIAL_SUFFIX}"):
        if existing.exists():
            return [f"{json_path}: run {run_id!r} is already in the archive ({existing}); give it another run_id or import into another archive"]
    return []


def _write_imported(source: _Source, staging: Path, default_campaign_id: str) -> Path:
    meta, time_s, channels = _load(source)
    return write_run(
        staging / f"{meta.run_id}.h5", time_s, channels, meta.conditions, kind=meta.kind,
        sample_rate_hz=meta.sample_rate_hz, run_id=meta.run_id,
        campaign_id=meta.campaign_id or default_campaign_id, started_utc=meta.started_utc,
        notes=meta.notes,
    )


def export_runs(
    source: str | os.PathLike, out_dir: str | os.PathLike, format_name: str
) -> tuple[list[Path], list[RunFile], list[DamagedRun]]:
    """Write every complete run of an archive (or one run file) as NAME.<format_name> + NAME.json.

    Returns the data files written, the runs skipped because they are not complete, and
    the files that could not be read (damaged). Nothing is written if any run breaks the
    interchange rules, a file would be replaced, or there is no run to export. Every file
    is written into a hidden staging folder first and published only once all are
    written: a new ``out_dir`` appears whole by one rename, an existing one gets its files
    renamed in; a killed export leaves only the staging folder, removed by the next
    import or export.
    """
    source, out_dir = Path(source), Path(out_dir)
    fmt = FORMATS[format_name]
    runs, damaged = _runs_to_export(source)
    chosen = [run for run in runs if run.state == "complete"]
    skipped = [run for run in runs if run.state != "complete"]
    if not chosen:
        found = f"{len(skipped)} incomplete and {len(damaged)} damaged run files" if runs or damaged else "no run files"
        raise InterchangeError([f"{source}: no complete run to export ({found}); give an archive with complete runs"])
    problems = _export_problems(chosen, out_dir, fmt)
    if problems:
        raise InterchangeError(problems)
    require_free_space(out_dir, sum(run_file_bytes(run.n_samples, len(run.channel_names)) * 3 for run in chosen))
    parent = out_dir if out_dir.is_dir() else out_dir.parent
    parent.mkdir(parents=True, exist_ok=True)
    with _staging(parent) as staging:
        for run in chosen:
            fmt.write(staging / f"{run.run_id}{fmt.suffix}", run.time_s(),
                      {name: run.channel(name) for name in run.channel_names}, run)
            (staging / f"{run.run_id}.json").write_text(json.dumps(meta_json(run), indent=2) + "\n", encoding="utf-8")
        names = [f"{run.run_id}{fmt.suffix}" for run in chosen]
        if out_dir.is_dir():
            for path in sorted(staging.iterdir()):
                if path.name != STAGING_LOCK:
                    _publish(path, out_dir)
        else:
            (staging / STAGING_LOCK).unlink()
            os.rename(staging, out_dir)
        fsync_directory(parent)
    return [out_dir / name for name in names], skipped, damaged


def _runs_to_export(source: Path) -> tuple[list[RunFile], list[DamagedRun]]:
    if source.is_dir():
        scanned = list(Archive(source).scan())
        return [r for r in scanned if isinstance(r, RunFile)], [r for r in scanned if isinstance(r, DamagedRun)]
    if not source.exists():
        raise InterchangeError([f"{source}: no such archive folder or run file"])
    try:
        run = RunFile(source)
    except RunFileError as exc:
        raise InterchangeError([str(exc)]) from None
    if run.state != "complete":
        raise InterchangeError([f"{source}: run {run.run_id} is {run.state}; only complete runs are exported"])
    return [run], []


def _export_problems(runs: list[RunFile], out_dir: Path, fmt: DataFormat) -> list[str]:
    problems: list[str] = []
    seen: dict[str, Path] = {}
    for run in runs:
        try:
            parse_meta(meta_json(run), f"run {run.run_id} ({run.path})", run.run_id)
            channel_names(list(run.channel_names), f"run {run.run_id} ({run.path})")
        except InterchangeError as exc:
            problems += exc.problems
        if run.run_id in seen:
            problems.append(f"{run.path}: run id {run.run_id!r} is also {seen[run.run_id]}; export them one at a time into different folders")
        seen[run.run_id] = run.path
        for target in (out_dir / f"{run.run_id}{fmt.suffix}", out_dir / f"{run.run_id}.json"):
            if target.exists():
                problems.append(f"{target} already exists; export into an empty --out folder or remove it")
    return problems


STAGING_PREFIX = ".regen-staging-"
STAGING_LOCK = ".lock"
CREATION_LOCK_WAIT_S = 10.0
"""How long to wait for the parent folder's lock (held for microseconds by another import
or export creating its staging folder; for a whole campaign by `regen run`)."""


@contextmanager
def _staging(parent: Path) -> Iterator[Path]:
    """A hidden folder in ``parent`` for files that appear only once all are written.

    Its creator holds a lock on ``.lock`` inside it (the kernel drops the lock when the
    process dies), so staging folders left by a killed import or export, which nobody
    holds, are removed here first.
    """
    with _folder_locked(parent):
        _remove_abandoned_staging(parent)
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=parent))
        lock = open(staging / STAGING_LOCK, "wb")
        fcntl.flock(lock, fcntl.LOCK_EX)
    try:
        yield staging
    finally:
        lock.close()
        shutil.rmtree(staging, ignore_errors=True)


@contextmanager
def _folder_locked(parent: Path) -> Iterator[None]:
    """An exclusive flock on the folder itself (no file is added to it) while a staging
    folder is created and locked, and abandoned ones are looked for: a staging folder found
    then without its lock is one whose creator died before locking it."""
    fd = os.open(parent, os.O_RDONLY)
    try:
        deadline = time.monotonic() + CREATION_LOCK_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise InterchangeError([f"{parent} is in use by another regen (a campaign being run or "
                                            "recorded into it): wait for it to finish, or choose another folder"]) from None
                time.sleep(0.01)
        yield
    finally:
        os.close(fd)


def _remove_abandoned_staging(parent: Path) -> None:
    """Staging folders nobody holds (the caller holds the folder's lock)."""
    for folder in parent.glob(STAGING_PREFIX + "*"):
        try:
            with open(folder / STAGING_LOCK, "rb") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue  # a live import or export
        except FileNotFoundError:
            pass  # its creator died between creating and locking it
        shutil.rmtree(folder, ignore_errors=True)


def _publish(path: Path, folder: Path) -> Path:
    """Move a finished file from staging into its folder (atomic rename, same filesystem)."""
    target = folder / path.name
    os.rename(path, target)
    return target
