"""The design of the next campaign: runs that tell the rivals apart (issue 22).

    proposal = propose(rivals, candidates, measured, noise, budget, sensors)

rivals: the explanations the diagnosis left (features.Rival, each calibrated on the
archive); candidates: the feasible grid (candidates.CandidateRun; feasibility is the
planner's, campaign/planning/); measured: the channels the rig records; noise: the
criterion's noise model. Every rival predicts every candidate (features.py), every pair's
T (criterion.py) is taken on the measured channels, and runs are chosen greedily by
separation per minute within the budget (greedy.py), for the pairs the grid can separate.
A pair the whole feasible grid cannot separate has no separating design with these
sensors, and no run is spent on it: the same candidates are then
judged on the channels the model has and the rig does not measure (a transducer at the
motor outlet, at the tank, on a chamber), and the sensor that separates them best is named.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from model.design.candidates import CandidateRun
from model.design.criterion import T_SEPARATED, NoiseModel, by_channel, discrimination, separation
from model.design.features import TANK, Features, Rival, predict_features
from model.design.greedy import Budget, Pair, select
from model.design.precision import information, poorly_determined, removed, select_for_precision


@dataclass(frozen=True)
class Sensor:
    """A transducer the rig could have: the model channel it would read, and the measured
    channel whose noise and model-form scatter it is given (a pressure transducer like the
    motor's)."""

    channel: str
    description: str
    like: str


@dataclass(frozen=True)
class ProposedRun:
    run: CandidateRun
    separation: dict[Pair, float]
    """sqrt(T) of this run alone, per pair."""
    decisive: dict[Pair, str]
    """Per pair, the channel where this run tells the two apart most."""
    outcomes: dict[str, dict[str, float]]
    """Rival -> channel -> its predicted mean over the record window (SI)."""
    narrows: dict[str, float] = field(default_factory=dict)
    """``cause.value`` -> the share of that poorly determined value's variance (precision.py)
    this run alone removes."""


@dataclass(frozen=True)
class SensorAdvice:
    sensor: Sensor
    run: CandidateRun
    separation: float
    """sqrt(T) on the sensor's channel alone, on that run."""
    outcomes: dict[str, float]
    """Rival -> its predicted mean of the sensor's channel on that run (SI)."""

    @property
    def separates(self) -> bool:
        return self.separation ** 2 >= T_SEPARATED


@dataclass(frozen=True)
class PairVerdict:
    pair: Pair
    design: float
    """sqrt(T) of the proposed design."""
    feasible: float
    """sqrt(T) of every feasible candidate together: the most the rig's sensors can do."""
    sensor: SensorAdvice | None = None

    @property
    def separated(self) -> bool:
        return self.design ** 2 >= T_SEPARATED

    @property
    def separable(self) -> bool:
        """Whether any feasible design separates the pair with the rig's sensors."""
        return self.feasible ** 2 >= T_SEPARATED


@dataclass(frozen=True)
class Proposal:
    runs: tuple[ProposedRun, ...]
    pairs: tuple[PairVerdict, ...]
    cost_s: float
    budget: Budget
    candidates: int
    unpropagated: tuple[str, ...] = ()
    """``cause.value`` whose uncertainty the criterion could not propagate (no analytic slope)."""

    @property
    def no_separating_design(self) -> tuple[PairVerdict, ...]:
        return tuple(p for p in self.pairs if not p.separable)


def propose(rivals: Sequence[Rival], candidates: Sequence[CandidateRun], measured: Sequence[str], noise: NoiseModel,
            budget: Budget, sensors: Sequence[Sensor] = (), precision: bool = True) -> Proposal:
    """The smallest greedy design within the budget that separates the rivals (see the
    module); with precision, then the runs that shrink what the rivals leave poorly
    determined, with what is left of the budget (precision.py)."""
    if len(rivals) < 2:
        raise ValueError("a design separates rivals: give at least two")
    extra = [s.channel for s in sensors if s.channel not in measured]
    predicted = [{r.cause: predict_features(r, c, [*recorded(c, measured), *extra]) for r in rivals} for c in candidates]
    pairs: list[Pair] = [(a.cause, b.cause) for a, b in combinations(rivals, 2)]
    t = {p: np.array([_t(f[p[0]], f[p[1]], noise, recorded(c, measured)) for c, f in zip(candidates, predicted)])
         for p in pairs}
    separable = {p: tk for p, tk in t.items() if float(np.sum(tk)) >= T_SEPARATED}
    chosen = select(candidates, separable, budget) if separable else []
    if precision:
        chosen += _for_precision(rivals, candidates, predicted, noise, measured, chosen, budget)
    runs = tuple(_proposed(candidates[k], predicted[k], pairs, noise, measured, rivals) for k in chosen)
    verdicts = []
    for p in pairs:
        verdict = PairVerdict(p, separation(float(np.sum(t[p][chosen]))), separation(float(np.sum(t[p]))))
        if not verdict.separable and sensors:
            verdict = PairVerdict(p, verdict.design, verdict.feasible,
                                  _best_sensor(p, candidates, predicted, noise, [s for s in sensors if s.channel in extra]))
        verdicts.append(verdict)
    unpropagated = sorted({f"{r}.{n}" for f in predicted for r, rf in f.items() for n in rf.unpropagated})
    return Proposal(runs, tuple(verdicts), budget.cost_s([r.run for r in runs]), budget, len(candidates),
                    tuple(unpropagated))


def recorded(run: CandidateRun, measured: Sequence[str]) -> list[str]:
    """The measured channels a run of this kind records and the diagnosis compares: no
    current in open circuit; offline, the generator's voltage and current."""
    if run.kind == "offline_generator":
        return [c for c in measured if c in ("voltage_v", "current_a")]
    return [c for c in measured if not (run.load_ohm is None and c == "current_a")]


def _t(a: Features, b: Features, noise: NoiseModel, channels: Sequence[str]) -> float:
    return discrimination(a, b, noise, a.of(channels))


def _for_precision(rivals: Sequence[Rival], candidates: Sequence[CandidateRun],
                   predicted: Sequence[Mapping[str, Features]], noise: NoiseModel, measured: Sequence[str],
                   chosen: Sequence[int], budget: Budget) -> list[int]:
    infos = [[information(f[r.cause], noise, recorded(c, measured)) for r in rivals]
             for c, f in zip(candidates, predicted)]
    first = predicted[0]
    priors = [(first[r.cause].std, poorly_determined(first[r.cause], r.params.values())) for r in rivals]
    return select_for_precision(candidates, infos, priors, chosen, budget)


def _narrows(features: Mapping[str, Features], rivals: Sequence[Rival], noise: NoiseModel,
             channels: Sequence[str]) -> dict[str, float]:
    """Each poorly determined value's variance share this run alone removes."""
    out = {}
    for r in rivals:
        f = features[r.cause]
        poorly = poorly_determined(f, r.params.values())
        info = information(f, noise, channels)
        for k in np.flatnonzero(poorly):
            out[f"{r.cause}.{f.parameters[k]}"] = removed(f.std, info, np.arange(f.std.size) == k)
    return out


def _proposed(run: CandidateRun, features: Mapping[str, Features], pairs: Sequence[Pair], noise: NoiseModel,
              measured: Sequence[str], rivals: Sequence[Rival]) -> ProposedRun:
    channels = recorded(run, measured)
    sep, decisive = {}, {}
    for p in pairs:
        a, b = features[p[0]], features[p[1]]
        sep[p] = separation(_t(a, b, noise, channels))
        per_channel = by_channel(a, b, noise, channels)
        decisive[p] = max(per_channel, key=lambda c: per_channel[c])
    outcomes = {r: {c: f.means[c] for c in channels} for r, f in features.items()}
    return ProposedRun(run, sep, decisive, outcomes, _narrows(features, rivals, noise, channels))


def _best_sensor(p: Pair, candidates: Sequence[CandidateRun], predicted: Sequence[Mapping[str, Features]],
                 noise: NoiseModel, sensors: Sequence[Sensor]) -> SensorAdvice | None:
    """The sensor, and the feasible run, on which the pair differs most."""
    best: SensorAdvice | None = None
    for s in sensors:
        if s.like not in noise.noise_std:
            continue
        sensor_noise = NoiseModel({**noise.noise_std, s.channel: noise.noise_std[s.like]},
                                  {**noise.form_std, s.channel: noise.form_std.get(s.like, 0.0)})
        for c, f in zip(candidates, predicted):
            a, b = f[p[0]], f[p[1]]
            sep = separation(discrimination(a, b, sensor_noise, a.of([s.channel])))
            if best is None or sep > best.separation:
                best = SensorAdvice(s, c, sep, {p[0]: a.means[s.channel], p[1]: b.means[s.channel]})
    return best


INTERNAL_SENSORS = (
    Sensor("p_motor_out_pa", "a pressure transducer at the motor outlet", like="p_motor_pa"),
    Sensor(TANK, "a pressure transducer at the tank (the return line)", like="p_motor_pa"),
    Sensor("p_cap_pa", "a pressure transducer on the cap-end chamber", like="p_motor_pa"),
    Sensor("p_rod_pa", "a pressure transducer on the rod-end chamber", like="p_motor_pa"),
)
"""Channels the model has that a rig may not measure, each as the transducer that would
(propose() judges those the rig lacks; a new transducer is given the noise and model-form
scatter of the motor's pressure transducer)."""
