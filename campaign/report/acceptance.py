"""The validation report's acceptance criteria and its verdict against them.

The criteria are a TOML file (campaigns/acceptance.toml is the default, docs/report.md):

    [nrmse_max]          # per channel: the largest NRMSE that passes
    force_n = 0.10
    p_motor_pa = 0.10

A run passes a channel when the channel's NRMSE over the run's settled cycles
(campaign/report/run_table.py) is at most the channel's limit. A channel without a limit,
or without an NRMSE (its measured range too small to normalise by), is not judged. A run
passes when every channel judged in it passes; the archive passes when every compared run
passes and at least one was judged. Runs the report could not compare are listed, not judged.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from campaign.planning.fields import did_you_mean

DEFAULT_ACCEPTANCE = Path(__file__).resolve().parents[2] / "campaigns" / "acceptance.toml"
TABLE = "nrmse_max"
PASS, FAIL = "pass", "fail"


class AcceptanceError(ValueError):
    """An acceptance file that cannot be used: the file, the field, what is wrong and the fix."""


@dataclass(frozen=True)
class Acceptance:
    """nrmse_max: channel name -> the largest NRMSE that passes; source: the file."""

    nrmse_max: dict[str, float]
    source: str

    def judge(self, channel: str, nrmse: float | None) -> str | None:
        """PASS, FAIL, or None when the channel is not judged (no limit, or no NRMSE)."""
        limit = self.nrmse_max.get(channel)
        if limit is None or nrmse is None:
            return None
        return PASS if nrmse <= limit else FAIL


@dataclass(frozen=True)
class RunVerdict:
    run_id: str
    channels: dict[str, str]
    """channel -> PASS or FAIL, for the judged channels only."""

    @property
    def verdict(self) -> str | None:
        if not self.channels:
            return None
        return PASS if all(v == PASS for v in self.channels.values()) else FAIL

    @property
    def failed(self) -> list[str]:
        return [c for c, v in self.channels.items() if v == FAIL]


@dataclass(frozen=True)
class Verdict:
    acceptance: Acceptance
    runs: list[RunVerdict]

    @property
    def overall(self) -> str:
        judged = [r.verdict for r in self.runs if r.verdict is not None]
        return PASS if judged and all(v == PASS for v in judged) else FAIL

    def by_run(self) -> dict[str, RunVerdict]:
        return {r.run_id: r for r in self.runs}

    def channel_counts(self, channel: str) -> tuple[int, int]:
        """(runs passing, runs judged) for one channel."""
        judged = [r.channels[channel] for r in self.runs if channel in r.channels]
        return sum(v == PASS for v in judged), len(judged)

    def sentence(self) -> str:
        judged = [r for r in self.runs if r.verdict is not None]
        passed = [r for r in judged if r.verdict == PASS]
        if not judged:
            return (f"FAIL: no compared run has a channel with a limit in {self.acceptance.source}, so nothing was "
                    "judged; give limits for the channels the runs record.")
        failed = sorted({c for r in judged for c in r.failed})
        tail = f"; failing channels: {', '.join(failed)}" if failed else ""
        return (f"{self.overall.upper()}: {len(passed)} of {len(judged)} judged runs within the NRMSE limits of "
                f"{self.acceptance.source}{tail}.")

    def to_json(self) -> dict:
        return {
            "overall": self.overall,
            "acceptance_file": self.acceptance.source,
            "nrmse_max": self.acceptance.nrmse_max,
            "runs": [{"run_id": r.run_id, "verdict": r.verdict, "channels": r.channels} for r in self.runs],
        }


def judge(acceptance: Acceptance, metrics: Iterable[Mapping]) -> Verdict:
    """The verdict on each compared run (metrics: the report's per-run rows)."""
    runs = []
    for m in metrics:
        channels = {c: acceptance.judge(c, value) for c, value in m["nrmse"].items()}
        runs.append(RunVerdict(m["run_id"], {c: v for c, v in channels.items() if v is not None}))
    return Verdict(acceptance, runs)


def load_acceptance(path: str | Path | None, channels: Iterable[str]) -> Acceptance:
    """The criteria in path (None: DEFAULT_ACCEPTANCE); channels: the names a limit may have."""
    path = Path(path) if path is not None else DEFAULT_ACCEPTANCE
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise AcceptanceError(f"acceptance file {path} does not exist; give an existing file, e.g. "
                              f"{DEFAULT_ACCEPTANCE}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AcceptanceError(f"acceptance file {path} cannot be read ({exc}); give a readable TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise AcceptanceError(f"acceptance file {path} is not valid TOML ({exc}); fix the line it names") from None
    return Acceptance(_limits(data, path, set(channels)), str(path))


def _limits(data: Mapping, path: Path, channels: set[str]) -> dict[str, float]:
    for key in data:
        if key != TABLE:
            _fail(path, key, "unknown key", did_you_mean(key, [TABLE]))
    table = data.get(TABLE)
    if not isinstance(table, Mapping) or not table:
        _fail(path, TABLE, "missing or empty", f"add a [{TABLE}] table with one limit per channel, e.g. force_n = 0.10")
    limits = {}
    for channel, value in table.items():
        field = f"{TABLE}.{channel}"
        if channel not in channels:
            _fail(path, field, "not a compared channel", did_you_mean(channel, channels))
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            _fail(path, field, f"must be a positive number (an NRMSE, a fraction of the measured range), got {value!r}",
                  f"write {channel} = 0.10")
        limits[channel] = float(value)
    return limits


def _fail(path: Path, field: str, problem: str, fix: str) -> NoReturn:
    raise AcceptanceError(f"acceptance file {path}: {field}: {problem}\n  fix: {fix}")
