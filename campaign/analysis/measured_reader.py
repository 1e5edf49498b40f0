"""Archive glue for every comparison with the model: a run file read into memory as
model.comparison's MeasuredRun, for the diagnosis (campaign/analysis/diagnosis.py) and the
validation report (campaign/report/run_comparison.py) alike.

A comparison reads what a rig records and nothing else: time stamps, channels and the
run's conditions. A run file's parameter snapshot (the set a simulated rig ran with) is
never read.
"""

from __future__ import annotations

import math

from campaign.planning.runs import known
from daq.runfile import RunFile
from model.comparison.measured_run import MeasuredRun


def measured_run(run: RunFile) -> MeasuredRun:
    """One run file read into memory, named by campaign_id/run_id (unique in an archive of campaigns)."""
    return MeasuredRun(
        run_id=_unique_id(run), kind=run.kind, time_s=run.time_s(),
        channels={name: run.channel(name) for name in run.channel_names},
        sample_rate_hz=run.sample_rate_hz,
        load_ohm=run.condition("load_ohm"), accumulator_l=known(run.condition("accumulator_l"), "accumulator_l"),
        frequency_hz=run.condition("frequency_hz"), amplitude_m=run.condition("amplitude_m"),
        quantisation={name: info.quantisation_step for name, info in run.channel_info.items()
                      if math.isfinite(info.quantisation_step)},
    )


def _unique_id(run: RunFile) -> str:
    return f"{run.campaign_id}/{run.run_id}" if run.campaign_id else run.run_id
