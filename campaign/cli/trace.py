"""`regen trace decode`: the quick look at a raw CAN trace (daq/trace_decode.py, docs/can-trace.md).

Exit codes: 0 read; 2 bad input (no such file, a format python-can does not read, a file
that does not parse).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import console, fail, write_json

trace_app = typer.Typer(help="Raw CAN traces of the rig bus (written by regen run --can-trace).",
                        no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(trace_app, name="trace")


@trace_app.command("decode")
def decode_command(
    file: Annotated[Path, typer.Argument(help="a trace: .blf, .asc, .log (candump -L), .mf4 or .csv")],
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary as JSON (- for stdout: then nothing else is printed)")] = None,
    summary_only: Annotated[bool, typer.Option("--summary", help="print the summary only, not every frame")] = False,
) -> None:
    """Print every frame decoded through daq/regen.dbc, then counts per message,
    sequence-counter gaps and bus load."""
    from daq.codec import Codec
    from daq.trace_decode import TraceReadError, decoded_lines, summarize

    codec = Codec()
    quiet = json_out is not None and str(json_out) == "-"
    try:
        if not (summary_only or quiet):
            sys.stdout.writelines(line + "\n" for line in decoded_lines(file, codec))
        summary = summarize(file, codec=codec)
    except TraceReadError as exc:
        fail(str(exc))
    if not quiet:
        print_summary(summary)
    if json_out is not None:
        write_json(json_out, summary.as_json())


def print_summary(summary) -> None:
    console.print(f"{summary.path}: {summary.frames} frames over {summary.duration_s:.3f} s", markup=False)
    console.print(f"{'message':<20} {'id':>5} {'received':>9} {'sent':>9}")
    for message in summary.messages:
        console.print(f"{message.name:<20} {message.frame_id:>5X} {message.received:>9} {message.sent:>9}", markup=False)
    console.print(f"undecodable frames: {summary.undecodable}", markup=False)
    for example in summary.undecodable_examples:
        console.print(f"  {example}", markup=False)
    console.print(f"sensor acquisitions: {summary.acquisitions}; sequence gaps: {len(summary.gaps)}")
    for gap in summary.gaps:
        what = f"{gap.missing} {gap.unit} missing" if gap.missing > 0 else "out of order"
        console.print(f"  {gap.t_s:12.6f} s {gap.message}: expected {gap.expected}, got {gap.got} ({what})", markup=False)
    if summary.bus_load_unstuffed is not None:
        console.print(f"bus load at {summary.bitrate / 1e6:g}/{summary.data_bitrate / 1e6:g} Mbit/s: "
                      f"{summary.bus_load_unstuffed:.1%} unstuffed, {summary.bus_load_worst_case:.1%} worst case "
                      f"({summary.frames_per_s:,.0f} frames/s)")
