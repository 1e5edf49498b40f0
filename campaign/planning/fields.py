"""Reading typed fields out of parsed TOML tables, with errors that name the field and the fix.

Every reader takes the table, the key and the dotted path of the table in the file
(``blocks[2]``), so an error can say exactly where it is (``blocks[2].load_ohm``) and what
to write instead. Unknown keys get a "did you mean" from difflib.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Collection, Mapping
from typing import Any


class CampaignError(ValueError):
    """A campaign file that cannot be used: where (``field``), what is wrong and the fix."""

    def __init__(self, field: str, problem: str, fix: str, source: str = "") -> None:
        self.field = field
        self.problem = problem
        self.fix = fix
        self.source = source
        where = f"{source}: {field}" if source else field
        super().__init__(f"{where}: {problem}\n  fix: {fix}")

    def in_file(self, source: str) -> CampaignError:
        """The same error, naming the file it came from."""
        return CampaignError(self.field, self.problem, self.fix, source)


def join(path: str, key: str) -> str:
    shown = key if key.replace("_", "").replace("-", "").isalnum() else f'"{key}"'  # TOML's quoted key: "" or "a b"
    return f"{path}.{shown}" if path else shown


def did_you_mean(word: str, choices: Collection[str]) -> str:
    close = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else f"known: {', '.join(sorted(choices))}"


def reject_unknown(table: Mapping[str, Any], known: Collection[str], path: str) -> None:
    for key in table:
        if key not in known:
            raise CampaignError(join(path, key), "unknown key", did_you_mean(key, known))


def table(parent: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
    value = parent.get(key, {})
    if not isinstance(value, Mapping):
        raise CampaignError(join(path, key), f"must be a table, got {value!r}", f"write it as [{join(path, key)}]")
    return value


def text(parent: Mapping[str, Any], key: str, path: str, default: str | None = None) -> str:
    value = parent.get(key, default)
    if value is None:
        raise CampaignError(join(path, key), "missing", f'add {key} = "..."')
    if not isinstance(value, str) or not value.strip():
        raise CampaignError(join(path, key), f"must be a non-empty string, got {value!r}", f'write {key} = "..."')
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def positive(parent: Mapping[str, Any], key: str, path: str, example: str, default: float | None = None) -> float:
    """A positive number; `example` is a valid value shown in the fix (``"20.0"``)."""
    value = parent.get(key, default)
    return positive_value(value, join(path, key), f"{key} = {example}")


def positive_value(value: Any, field: str, example: str) -> float:
    if value is None:
        raise CampaignError(field, "missing", f"add {example}")
    if not _is_number(value) or value <= 0:
        raise CampaignError(field, f"must be a positive number, got {value!r}", f"write {example}")
    return float(value)


def non_negative(parent: Mapping[str, Any], key: str, path: str, example: str, default: float) -> float:
    """A number of at least 0 (0 turns something off); `example` as for `positive`."""
    value = parent.get(key, default)
    if not _is_number(value) or value < 0:
        raise CampaignError(join(path, key), f"must be a number of at least 0, got {value!r}", f"write {key} = {example}")
    return float(value)


def count(parent: Mapping[str, Any], key: str, path: str, default: int) -> int:
    value = parent.get(key, default)
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise CampaignError(
            join(path, key),
            f"must be a whole number of at least 1, got {value!r}",
            f"write {key} = {default}",
        )
    return value


def flag(parent: Mapping[str, Any], key: str, path: str, default: bool) -> bool:
    value = parent.get(key, default)
    if not isinstance(value, bool):
        raise CampaignError(
            join(path, key),
            f"must be true or false, got {value!r}",
            f"write {key} = {str(default).lower()}",
        )
    return value


def positive_list(parent: Mapping[str, Any], key: str, path: str, example: str) -> tuple[float, ...]:
    """A non-empty list of distinct positive numbers; `example` is a valid list (``"[11, 20]"``)."""
    field = join(path, key)
    value = parent.get(key)
    if value is None:
        raise CampaignError(field, "missing", f"add {key} = {example}")
    if _is_number(value):
        raise CampaignError(field, f"must be a list, got the single value {value!r}", f"write {key} = [{value!r}]")
    if not isinstance(value, list) or not value:
        raise CampaignError(field, f"must be a non-empty list of numbers, got {value!r}", f"write {key} = {example}")
    numbers = tuple(positive_value(item, f"{field}[{i}]", f"{key} = {example}") for i, item in enumerate(value))
    _reject_repeats(numbers, field)
    return numbers


def _reject_repeats(items: tuple[Any, ...], field: str) -> None:
    for i, item in enumerate(items):
        if item in items[:i]:
            raise CampaignError(
                f"{field}[{i}]",
                f"repeats {item!r}",
                "list each value once; use repetitions = N to repeat runs",
            )


def table_list(parent: Mapping[str, Any], key: str, path: str, example: str) -> list[Mapping[str, Any]]:
    field = join(path, key)
    value = parent.get(key)
    if value is None:
        raise CampaignError(field, "missing", f"add {key} = {example}")
    if not isinstance(value, list) or not value or not all(isinstance(item, Mapping) for item in value):
        raise CampaignError(field, f"must be a non-empty list of tables, got {value!r}", f"write {key} = {example}")
    return value
