"""The live view of a watched run (`regen run --watch` on a terminal; docs/watch.md), drawn
from the watch's latest snapshot (campaign/execution/watching.py's ``WatchSnapshot``):
nothing here predicts or computes a statistic, so the view costs the stream only its
drawing, a few times a second. Laid out for a terminal of 80 x 24 with the two progress
bars of `regen run`:

- a header: the run, the latest cycle, the reference learnt so far;
- per watched channel, two lines: the last cycle measured against predicted (braille, on
  the channel's own scale, written beside it) and a strip of the recent cycles' whitened
  features, one column a cycle, its height the root-mean-square of the channel's
  features, its colour their chi-squared tail probability (green: a cycle as the good
  ones, yellow: under 5 %, red: under 0.1 %);
- the statistics against their warn and stop lines: the cycle's chi-squared, the
  mechanism CUSUM nearest its stop line, the unexplained CUSUM;
- the events so far (the latest ones when there are more than fit).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from rich.console import Console, ConsoleOptions, RenderResult
from rich.segment import Segment
from rich.text import Text
from scipy.stats import chi2

from campaign.execution.watching import WatchSnapshot
from campaign.report.braille import plot, runs
from daq.channels import CHANNEL_BY_NAME
from model.watch.detector import CHI_SQUARED, UNEXPLAINED, Event
from model.watch.signatures import GAIN

REFRESH_HZ = 4.0
"""The view (and `regen run`'s bars) is redrawn this often, in rich's own thread."""
MEASURED, PREDICTED, BOTH = "yellow", "cyan", "white"
PLOT_COLUMNS, PLOT_ROWS = 28, 2
LABEL_COLUMNS = 15
STRIP_CYCLES = 30
STRIP_FULL_RMS = 3.0
"""The root-mean-square whitened feature that fills a strip's two lines."""
YELLOW_P, RED_P = 0.05, 0.001
STATISTIC_COLUMNS, GAUGE_COLUMNS = 20, 24
GAUGE_HEADROOM = 1.25
"""A gauge's scale runs to this many times its highest line."""
EVENT_LINES = 2
BARS = " ▁▂▃▄▅▆▇█"
DISPLAY_UNITS = {"Pa": ("bar", 1e-5), "N": ("kN", 1e-3), "m": ("mm", 1e3), "m/s": ("mm/s", 1e3)}
"""SI units shown in the engineer's: name, factor."""


@lru_cache(maxsize=4)
def watch_view(snapshot: WatchSnapshot) -> Drawing:
    """The view of one snapshot (cached: a snapshot changes once a cycle, the view is
    redrawn a few times a second)."""
    return Drawing([header(snapshot), *channel_rows(snapshot), *statistics(snapshot), *events(snapshot.events)])


class Drawing:
    """Lines of text, each cut to the console's width, turned into segments once per width
    and replayed: the view is laid out once a cycle and redrawn a few times a second."""

    def __init__(self, lines: list[Text]) -> None:
        self.lines = lines
        self._segments: dict[int, list[Segment]] = {}

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        segments = self._segments.get(options.max_width)
        if segments is None:
            segments = []
            for line in self.lines:
                cut = line.copy()
                cut.truncate(options.max_width, overflow="ellipsis")
                segments.extend(cut.render(console))
                segments.append(Segment.line())
            self._segments[options.max_width] = segments
        yield from segments
def header(s: WatchSnapshot) -> Text:
    text = Text.assemble(("watch ", "bold"), (s.run_id, "bold"))
    text.append(f"  cycle {s.cycle}" if s.cycle is not None else "  waiting for the first cycle")
    if s.learnt < s.good_cycles:
        text.append(f"  learning {s.learnt}/{s.good_cycles}")
    if s.skipped or s.noisy:
        text.append(f"  skipped {s.skipped}, noisy {s.noisy}")
    text.append("  ")
    text.append("measured", MEASURED)
    text.append(" ")
    text.append("predicted", PREDICTED)
    return text


def channel_rows(s: WatchSnapshot) -> list[Text]:
    """Per channel two lines: its name and scale, the last cycle's curves, the strip."""
    z = s.z[-STRIP_CYCLES:]
    lines = []
    for k, channel in enumerate(s.channels):
        label, factor, unit = display(channel)
        measured, predicted = s.measured[channel] * factor, s.predicted[channel] * factor
        curves = plot([(measured, MEASURED), (predicted, PREDICTED)], PLOT_COLUMNS, PLOT_ROWS, BOTH)
        lo, hi = min(measured.min(), predicted.min()), max(measured.max(), predicted.max())
        strip = strip_lines(z[:, k, :]) if z.size else [Text(), Text()]
        scale = Text(f"{lo:.3g}–{hi:.3g} {unit}", "dim")
        lines.append(row((Text(label), LABEL_COLUMNS), (curves[0], PLOT_COLUMNS), (strip[0], STRIP_CYCLES)))
        lines.append(row((scale, LABEL_COLUMNS), (curves[1], PLOT_COLUMNS), (strip[1], STRIP_CYCLES)))
    return lines


def row(*cells: tuple[Text, int]) -> Text:
    """Cells each cut or padded to its width, one space apart (a table's row, for a tenth
    of a table's layout time)."""
    line = Text(no_wrap=True, overflow="ellipsis")
    for i, (cell, width) in enumerate(cells):
        cell = cell.copy()
        cell.truncate(width, overflow="ellipsis", pad=True)
        line.append_text(cell if i == 0 else Text(" ").append_text(cell))
    return line


def display(channel: str) -> tuple[str, float, str]:
    """A channel's short name, the factor from SI to its display unit, and that unit."""
    unit = CHANNEL_BY_NAME[channel].unit if channel in CHANNEL_BY_NAME else ""
    shown, factor = DISPLAY_UNITS.get(unit, (unit, 1.0))
    suffix = "_" + unit.replace("/", "_").replace("*", "").lower()
    return channel.removesuffix(suffix) if unit else channel, factor, shown


def strip_lines(z: np.ndarray) -> list[Text]:
    """(cycles, features) of one channel as two lines of bars, oldest first."""
    q = z.shape[1]
    yellow, red = _tail_lines(q)
    squared = np.sum(z * z, axis=1)
    eighths = np.minimum(16, np.round(np.sqrt(squared / q) / STRIP_FULL_RMS * 16)).astype(int)
    colours = ["red" if v > red else "yellow" if v > yellow else "green" for v in squared]
    top = "".join(BARS[max(0, e - 8)] for e in eighths)
    bottom = "".join(BARS[min(8, e)] if e else "▁" for e in eighths)
    return [runs(top, colours), runs(bottom, colours)]


@lru_cache(maxsize=8)
def _tail_lines(q: int) -> tuple[float, float]:
    """|z|^2 of q whitened features at the yellow and red tail probabilities."""
    return float(chi2.isf(YELLOW_P, q)), float(chi2.isf(RED_P, q))


def statistics(s: WatchSnapshot) -> list[Text]:
    """The chi-squared, the mechanism CUSUM nearest its stop line, the unexplained CUSUM,
    each against its lines; before the reference is learnt, how far that has come."""
    step = s.step
    if step is None:
        return [Text(f"learning the reference from the first {s.good_cycles} cycles ({s.learnt} so far): "
                     "no statistics yet", "dim")]
    mechanisms = [n for n in step.statistics if n not in (CHI_SQUARED, UNEXPLAINED)]
    nearest = max(mechanisms, key=lambda n: step.statistics[n] / step.stop[n])
    lines = []
    for name, label in ((CHI_SQUARED, "chi² of the cycle"), (nearest, cusum_label(nearest)),
                        (UNEXPLAINED, "CUSUM unexplained")):
        value, warn, stop = step.statistics[name], step.warn[name], step.stop[name]
        marks = f"{value:7.1f}  warn {warn:.1f}" + (f"  stop {stop:.1f}" if math.isfinite(stop) else "")
        lines.append(row((Text(label), STATISTIC_COLUMNS), (gauge(value, warn, stop), GAUGE_COLUMNS),
                         (Text(marks), 80 - STATISTIC_COLUMNS - GAUGE_COLUMNS - 2)))
    return lines


def cusum_label(statistic: str) -> str:
    """'cusum+:rectifier_drop(rectifier_drop_v)' as 'CUSUM rectifier_drop +', a gain's by its channel."""
    side, direction = statistic.removeprefix("cusum").split(":", 1)
    mechanism, parameter = direction.rstrip(")").split("(", 1)
    if parameter.startswith(GAIN):
        return f"CUSUM gain {display(parameter.removeprefix(GAIN))[0]} {side}"
    return f"CUSUM {mechanism} {side}"


def gauge(value: float, warn: float, stop: float, columns: int = GAUGE_COLUMNS) -> Text:
    """A bar of the value against the warn (yellow) and stop (red) lines; '>' past the scale."""
    top = GAUGE_HEADROOM * (stop if math.isfinite(stop) else warn)
    filled = min(columns, int(round(max(value, 0.0) / top * columns)))
    colour = "red" if value > stop else "yellow" if value > warn else "green"
    marks = {min(columns - 1, int(round(warn / top * columns))): "yellow"}
    if math.isfinite(stop):
        marks[min(columns - 1, int(round(stop / top * columns)))] = "red"
    text = Text()
    for i in range(columns):
        if i in marks:
            text.append("┃", marks[i])
        elif i == columns - 1 and value > top:
            text.append(">", colour)
        else:
            text.append("━" if i < filled else "─", colour if i < filled else "dim")
    return text


def events(raised: tuple[Event, ...]) -> list[Text]:
    """The latest EVENT_LINES events, one line each, numbered of all so far."""
    if not raised:
        return [Text("no events", "dim")]
    lines = []
    for i, e in enumerate(raised[-EVENT_LINES:], start=max(1, len(raised) - EVENT_LINES + 1)):
        colour = "bold red" if e.action == "stop" else "bold yellow"
        line = Text.assemble(f"{i}/{len(raised)} ", (f"{e.action:<4}", colour),
                             f" cycle {e.cycle} (onset {e.onset_cycle}) ", (e.mechanism, "bold"),
                             f" on {e.channel}: {e.value:.1f} > {e.threshold:.1f} ({e.statistic})")
        line.no_wrap, line.overflow = True, "ellipsis"
        lines.append(line)
    return lines
