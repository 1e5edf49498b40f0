"""The nominal model the diagnosis starts from: the paper's, re-identified by the
paper's own methods on the training runs only (issue 5's identification,
campaign/analysis/identification.py), so that the held-out runs stay unseen.

Identification needs open-circuit, loaded and offline runs (Section 4). When the
training share lacks them, the given parameter set is the nominal model as it is, and
the diagnosis says so. What identification determined goes on as the diagnosis's priors,
its evidence as the starts of the matching mechanisms' fits (``Nominal.identified``). Offline runs hold no condition a diagnosis holds out (they do not
drive the hydraulics), so they always calibrate.
"""

from __future__ import annotations

import os
from collections.abc import Collection
from dataclasses import dataclass, field

from campaign.analysis.identification import (
    IDENTIFYING,
    ArchiveIdentification,
    identified_parameters,
    read_records,
    read_rest_readings,
)
from model.diagnosis.priors import Identified, identified
from model.identification import IdentificationError, identify
from model.parameters import ParameterSet
from model.progress import Stages, stage

CALIBRATION_READING = "reading runs to calibrate"


@dataclass(frozen=True)
class Nominal:
    params: ParameterSet
    source: str
    """How the nominal parameters were obtained, in a sentence."""
    identified: Identified = field(default_factory=Identified)
    """What identification determined, with intervals, and the evidence it reported: the
    diagnosis's priors and starts (model/diagnosis/priors.py); empty where nothing was identified."""


def calibrate_nominal(archive: str | os.PathLike, train_run_ids: Collection[str], base: ParameterSet,
                      identify_parameters: bool = True, stages: Stages | None = None) -> Nominal:
    """base re-identified on the training runs (and the offline runs), where possible;
    stages shows the runs read, then the identification's steps."""
    if not identify_parameters:
        return Nominal(base, f"the parameter set {base.name} as given (identification not asked for)")
    plain = {run_id.rsplit("/", 1)[-1] for run_id in train_run_ids}
    records, skipped = read_records(archive, progress=stage(stages, CALIBRATION_READING))
    training = [r for r in records if r.run_id in plain or r.kind == "offline_generator"]
    try:
        identification = identify(training, base, read_rest_readings(archive, plain), stage(stages, IDENTIFYING))
        result = ArchiveIdentification(str(archive), identification, training, skipped)
    except IdentificationError as exc:
        reason = " ".join(str(exc).split())
        return Nominal(base, f"the parameter set {base.name} as given: the training runs cannot be identified ({reason})")
    used = ", ".join(result.identification.runs_used)
    return Nominal(identified_parameters(base, result),
                   f"the parameter set {base.name} re-identified by the paper's methods (Section 4) on {used}",
                   identified(identification))
