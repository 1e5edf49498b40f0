"""`python -m campaign.cli`: the `regen` command."""

from campaign.cli.app import app

app()
