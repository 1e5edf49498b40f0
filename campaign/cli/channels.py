"""`regen channels` (hidden, for developers): the generated channel kernel and docs table."""

from __future__ import annotations

import typer

from campaign.cli.common import console


def channels_command() -> None:
    """Regenerate the added mechanisms' kernel (model/added_mechanisms/), then the
    derived-channel kernel and docs/model.md's channel table from model/derived.py (for
    developers)."""
    from pathlib import Path

    from model.added_mechanisms import write_kernel
    from model.derived import ROOT, write_generated

    for path in (Path(write_kernel()), *write_generated()):
        console.print(f"wrote {path.relative_to(ROOT)}")


def register(app: typer.Typer) -> None:
    app.command("channels", hidden=True)(channels_command)
