"""The `regen` command line (typer commands only; nothing outside this package imports it)."""

from campaign.cli.app import app

__all__ = ["app"]
