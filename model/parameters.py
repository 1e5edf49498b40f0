"""Parameter sets: TOML files a user reads and edits, validated on load.

A parameter set is one file per source (the paper's is `parameters/wang2016.toml`, an
identified one is written by `regen identify`). Each parameter is a table with `value`,
`unit` and `source`, optionally `status = "to be identified"`, `min` and `max`.

The packaged default set is the schema: it fixes every parameter's name, unit and range.
A user file may give any subset of them (the rest keep the default values); every name it
gives must be known and carry the same unit.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import tomli_w

from model.added_mechanisms import added_mechanisms

DEFAULT_SET = "wang2016"


class ParameterError(ValueError):
    """A parameter file or override is wrong; the message names the field and the fix."""


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float
    unit: str
    source: str = ""
    status: str = ""
    min: float | None = None
    max: float | None = None

    def check_range(self, origin: str) -> None:
        low_ok = self.min is None or self.value >= self.min
        high_ok = self.max is None or self.value <= self.max
        positive_ok = self.min is not None or self.value > 0
        if not (low_ok and high_ok and positive_ok and math.isfinite(self.value)):
            bounds = f"[{self.min}, {self.max}]" if self.min is not None else "> 0"
            raise ParameterError(
                f"{origin}: {self.name} = {self.value!r} {self.unit} is out of range; "
                f"allowed {bounds}"
            )


@dataclass(frozen=True)
class ParameterSet:
    """An immutable, validated mapping name -> Parameter."""

    name: str
    parameters: Mapping[str, Parameter] = field(repr=False)

    def __getitem__(self, name: str) -> float:
        return self.parameters[name].value

    def __iter__(self) -> Iterator[str]:
        return iter(self.parameters)

    def __contains__(self, name: object) -> bool:
        return name in self.parameters

    def values(self) -> dict[str, float]:
        return {n: p.value for n, p in self.parameters.items()}

    def with_values(self, overrides: Mapping[str, float | str], origin: str = "override") -> ParameterSet:
        """A copy with some values replaced, each checked against the schema's range."""
        updated = dict(self.parameters)
        for name, value in overrides.items():
            known = _known(name, self.parameters, origin)
            updated[name] = replace(known, value=_as_float(value, name, origin), source=origin)
            updated[name].check_range(origin)
        return ParameterSet(self.name, updated)

    def to_toml(self, title: str = "") -> str:
        """The set as a parameter file, in the same form as the packaged one: the title as
        comment lines, then one table per parameter (written by tomli-w, so any text in a
        source or unit reads back as it was)."""
        header = "".join(f"# {line}\n" for line in (title or f"Parameter set {self.name}").splitlines())
        return header + "\n" + tomli_w.dumps({p.name: _table(p) for p in self.parameters.values()})


def load_parameters(
    path: str | Path | None = None, overrides: Mapping[str, float | str] | None = None
) -> ParameterSet:
    """Load the default set, then a user file on top of it, then overrides."""
    schema = _default_set()
    params = schema if path is None else _merge_file(schema, Path(path))
    if overrides:
        params = params.with_values(overrides, origin="--set")
    return params


def parse_assignment(text: str) -> tuple[str, float]:
    """Parse a CLI `NAME=VALUE` override."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ParameterError(f"--set {text!r}: expected NAME=VALUE, e.g. --set j_t_kg_m2=0.03")
    return name.strip(), _as_float(value.strip(), name.strip(), "--set")


def _default_set() -> ParameterSet:
    text = resources.files("model").joinpath("parameter_sets", f"{DEFAULT_SET}.toml").read_text()
    table = tomllib.loads(text)
    params = {name: _parse_entry(name, entry, f"{DEFAULT_SET}.toml") for name, entry in table.items()}
    params.update(_added_parameters())
    for p in params.values():
        p.check_range(f"{DEFAULT_SET}.toml")
    return ParameterSet(DEFAULT_SET, params)


def _added_parameters() -> dict[str, Parameter]:
    """The parameters of the mechanisms added one to a file (model/added_mechanisms/), at 0
    (the term off): the packaged set's schema, though no parameter file lists them."""
    return {p.name: Parameter(p.name, 0.0, p.unit, f"added mechanism {e.id}: {p.meaning} (model/added_mechanisms/{e.id}.py)",
                              min=0.0, max=p.upper)
            for e in added_mechanisms() for p in e.parameters}


def _merge_file(schema: ParameterSet, path: Path) -> ParameterSet:
    origin = str(path)
    if not path.is_file():
        raise ParameterError(f"{origin}: no such parameter file; give a TOML file like {DEFAULT_SET}.toml")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{origin}: not valid TOML ({exc}); fix the syntax at that line") from exc
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{origin}: not UTF-8 text (byte {exc.start}: {exc.reason}); save it as UTF-8 TOML") from None
    except OSError as exc:
        raise ParameterError(f"{origin}: cannot be read ({exc.strerror}); give a readable TOML file") from None
    merged = dict(schema.parameters)
    for name, entry in table.items():
        known = _known(name, schema.parameters, origin)
        given = _parse_entry(name, entry, origin)
        if given.unit != known.unit:
            raise ParameterError(
                f"{origin}: {name} has unit {given.unit!r}; this parameter is in {known.unit!r} "
                f"(convert the value and write unit = \"{known.unit}\")"
            )
        merged[name] = replace(known, value=given.value, source=given.source or origin, status=given.status)
        merged[name].check_range(origin)
    return ParameterSet(path.stem, merged)


def _parse_entry(name: str, entry: object, origin: str) -> Parameter:
    if not isinstance(entry, dict):
        raise ParameterError(f"{origin}: {name} must be a table with value and unit, e.g. [{name}] value = 1.0 unit = \"...\"")
    unknown = set(entry) - {"value", "unit", "source", "status", "min", "max"}
    if unknown:
        raise ParameterError(f"{origin}: {name} has unknown field(s) {sorted(unknown)}; allowed: value, unit, source, status, min, max")
    for required in ("value", "unit"):
        if required not in entry:
            raise ParameterError(f"{origin}: {name} is missing its {required!r}; add {required} = ...")
    return Parameter(
        name=name,
        value=_field_number(entry, "value", name, origin),
        unit=str(entry["unit"]),
        source=str(entry.get("source", "")),
        status=str(entry.get("status", "")),
        min=None if "min" not in entry else _field_number(entry, "min", name, origin),
        max=None if "max" not in entry else _field_number(entry, "max", name, origin),
    )


def _field_number(entry: Mapping[str, object], field: str, name: str, origin: str) -> float:
    """A numeric field of a parameter's table (value, min, max); ParameterError names the
    file, the parameter and the field."""
    fix = f"write it as a number, e.g. {field} = 0.5" + ("" if field == "value" else f", or leave {field} out")
    return _as_float(entry[field], f"{name}'s {field}", origin, fix)


def _known(name: str, schema: Mapping[str, Parameter], origin: str) -> Parameter:
    if name in schema:
        return schema[name]
    close = difflib.get_close_matches(name, list(schema), n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known parameters are listed in {DEFAULT_SET}.toml"
    raise ParameterError(f"{origin}: unknown parameter {name!r}; {hint}")


def _as_float(value: object, name: str, origin: str, fix: str = "") -> float:
    """`value` as a float; ParameterError naming `name` and the fix (default: the --set form)."""
    fix = fix or f"write e.g. {name}=0.5"
    if isinstance(value, bool):
        raise ParameterError(f"{origin}: {name} must be a number, not {value!r}; {fix}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{origin}: {name} = {value!r} is not a number; {fix}") from None


def _table(p: Parameter) -> dict[str, float | str]:
    """One parameter as its file's table: value, unit, source, and status, min, max where set."""
    table: dict[str, float | str] = {"value": p.value, "unit": p.unit, "source": p.source}
    optional: dict[str, float | str | None] = {"status": p.status or None, "min": p.min, "max": p.max}
    return table | {k: v for k, v in optional.items() if v is not None}
