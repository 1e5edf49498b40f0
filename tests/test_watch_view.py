"""The live view of `regen run --watch` (campaign/report/live_view.py): drawn from the live
watch fed a rig whose fault is hidden from it, its events panel showing what the watch
raised, in 80 x 24; its parts on cases whose drawing is known; and (slow) real
subprocesses of `regen run --watch`: on a terminal (a pseudo-terminal) the view is drawn,
with --no-live or into a pipe nothing of it is, and no sample is lost either way."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import struct
import subprocess
import termios

import numpy as np
import pytest
from rich.console import Console

from campaign.execution.watching import LiveWatch, WatchSnapshot
from campaign.report.braille import plot
from campaign.report.live_view import EVENT_LINES, gauge, strip_lines, watch_view
from daq.runfile import RunFile
from tests.cli import REGEN, ROOT
from tests.watch_rig import watched_campaign

GOOD = 30
RATE_HZ = 1000.0
BLOCK = 100
"""Samples handed to the watch at a time, as the executor hands it a sensor block."""
BRAILLE = re.compile("[\u2801-\u28ff]")


def drawn(renderable, width: int = 80) -> str:
    console = Console(record=True, width=width, height=24, force_terminal=True, color_system="truecolor")
    console.print(renderable)
    return console.export_text()


@pytest.fixture(scope="module")
def faulted():
    """The live watch fed, block by block, a recorded rig variant whose rectifier drop steps
    by a hidden amount at a hidden time after the good cycles: the watch, the events it
    handed to the executor, and the cycle the step fell in."""
    from model import load_parameters
    from model.watch import Settings
    from tests.watch_rig import Change, Recording, record

    rng = np.random.default_rng(2323)
    seed, at_s, drop = int(rng.integers(1, 50)), GOOD + 2.0 + 2.0 * float(rng.random()), float(rng.uniform(0.5, 1.0))
    run = record(Recording(seed, GOOD + 8.5, rate_hz=RATE_HZ, changes=[Change(at_s, {"rectifier_drop_v": drop})]))
    watch = LiveWatch(load_parameters(), "faulted", 1.0, 0.025, 20.0, 0.32, RATE_HZ, Settings(good_cycles=GOOD))
    handed = []
    for first in range(0, run.time_s.size, BLOCK):
        watch.add(first, {c: v[first:first + BLOCK] for c, v in run.channels.items()})
        handed += watch.events()
    watch.close()
    handed += watch.events()
    return watch, [t.event for t in handed], int(np.floor(at_s - 0.05))


def test_the_view_of_a_hidden_step_shows_the_events_the_watch_raised(faulted):
    watch, handed, step_cycle = faulted
    snapshot = watch.snapshot
    assert handed and snapshot.events == tuple(handed)
    assert all(e.cycle >= step_cycle for e in handed), "an event before the fault"
    text = drawn(watch_view(snapshot))
    lines = text.rstrip("\n").split("\n")
    for e in handed[-EVENT_LINES:]:
        assert any(e.action in line and f"cycle {e.cycle} (onset {e.onset_cycle})" in line and e.mechanism in line
                   for line in lines), text
    assert f"watch faulted  cycle {snapshot.cycle}" in lines[0]
    assert snapshot.step is not None and f"warn {snapshot.step.warn['unexplained']:.1f}" in text
    channels = len(snapshot.channels)
    assert channels == 8 and len(lines) == 1 + 2 * channels + 3 + min(EVENT_LINES, len(handed)) <= 22  # + 2 bars
    assert all(len(line.rstrip()) <= 80 for line in lines)
    assert sum(len(BRAILLE.findall(line)) for line in lines) > 8 * channels  # the curves are drawn


def test_before_its_reference_the_view_says_how_far_the_learning_has_come():
    text = drawn(watch_view(WatchSnapshot("early", 60, 12)))
    assert "learning 12/60" in text and "no statistics yet" in text and "no events" in text
    assert not BRAILLE.search(text)


def test_a_gauge_fills_to_its_value_and_marks_its_lines_in_order():
    below, between, past = gauge(2.0, 4.0, 8.0, 20), gauge(6.0, 4.0, 8.0, 20), gauge(12.0, 4.0, 8.0, 20)
    assert [g.plain.count("━") for g in (below, between)] == [4, 11]  # 2 and 6 of a scale of 10, less a mark
    assert below.plain.index("┃") == 8 and below.plain.rindex("┃") == 16
    assert past.plain.endswith(">") and "─" not in past.plain
    colours = [{str(span.style) for span in g.spans if g.plain[span.start] == "━"} for g in (below, between, past)]
    assert colours == [{"green"}, {"yellow"}, {"red"}]
    assert gauge(5.0, 4.0, float("inf"), 20).plain.count("┃") == 1  # the chi-squared only warns


def test_a_strip_grows_and_reddens_with_the_whitened_features():
    z = np.array([[0.0] * 5, [1.0] * 5, [1.6] * 5, [6.0] * 5])  # |z|^2 0, 5, 12.8 (p < 5 %), 180
    top, bottom = strip_lines(z)
    assert bottom.plain == "▁▅██" and top.plain == "  ▁█"
    assert [str(span.style) for span in bottom.spans for _ in range(span.start, span.end)] == [
        "green", "green", "yellow", "red"]


def test_braille_curves_share_a_scale_and_colour_where_they_overlap():
    rising = np.linspace(0.0, 1.0, 50)
    lines = plot([(rising, "yellow"), (rising, "cyan")], 10, 2, both="white")
    assert lines[0].plain[0] == "\u2800" and lines[1].plain[-1] == "\u2800"  # low on the left, high on the right
    assert {str(s.style) for line in lines for s in line.spans if line.plain[s.start] != "\u2800"} == {"white"}
    apart = plot([(np.zeros(50), "yellow"), (np.ones(50), "cyan")], 10, 2)
    assert set(apart[0].plain) == {"\u2809"} and set(apart[1].plain) == {"\u28c0"}
    assert {str(s.style) for s in apart[0].spans} == {"cyan"} and {str(s.style) for s in apart[1].spans} == {"yellow"}


def _recorded(tmp_path, tag: str, *flags: str, terminal: bool) -> tuple[str, RunFile]:
    """`regen run` of the one-run campaign with flags, its output into a pipe or into an
    80 x 24 pseudo-terminal; the output (escape sequences left out) and the run file."""
    spec, archive = tmp_path / f"{tag}.toml", tmp_path / tag
    spec.write_text(watched_campaign("view", tag, record_s=20, good_cycles=16))
    args = [*REGEN, "run", str(spec), "--out", str(archive), "--yes", *flags]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm-256color", "COLUMNS": "80", "LINES": "24"}
    if terminal:
        out = _in_a_terminal(args, env)
    else:
        proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        out = proc.stdout
    return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out), RunFile(next(archive.rglob("*.h5")))


def _in_a_terminal(args: list[str], env: dict[str, str]) -> str:
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    proc = subprocess.Popen(args, cwd=ROOT, stdin=child, stdout=child, stderr=child, env=env)
    os.close(child)
    out = b""
    while True:
        try:
            data = os.read(main, 1 << 16)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        out += data
    os.close(main)
    assert proc.wait(timeout=600) == 0, out.decode(errors="replace")[-2000:]
    return out.decode(errors="replace")


def _lossless(run: RunFile) -> None:
    assert run.state == "complete" and run.n_samples == 20 * 1000 and run.gaps().empty


@pytest.mark.slow
def test_run_watch_on_a_terminal_draws_the_view_and_loses_no_sample(tmp_path):
    out, run = _recorded(tmp_path, "terminal", "--watch", terminal=True)
    _lossless(run)
    assert f"watch {run.run_id}  cycle" in out and "chi² of the cycle" in out and "CUSUM unexplained" in out
    assert len(BRAILLE.findall(out)) > 1000


@pytest.mark.slow
def test_run_watch_into_a_pipe_or_with_no_live_prints_nothing_of_the_view(tmp_path):
    piped, run = _recorded(tmp_path, "piped", "--watch", terminal=False)
    _lossless(run)
    plain, _ = _recorded(tmp_path, "plain", terminal=False)
    digits = re.compile(r"\d")
    assert digits.sub("0", piped).replace("piped", "plain") == digits.sub("0", plain)
    unlive, run = _recorded(tmp_path, "unlive", "--watch", "--no-live", terminal=True)
    _lossless(run)
    assert "━" in unlive and not BRAILLE.search(unlive) and "chi²" not in unlive and "no events" not in unlive
