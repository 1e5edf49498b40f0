"""The watch (issue 23, model/watch/) on a simulated rig that changes mid-run: the table of
detection delays, causes named, and false alarms in docs/watch.md.

    python bench/watch.py [--seeds 5] [--null-hours 2] [--good-cycles 60]

Each seed draws a rig variant (tests/watch_rig.py: the nominal model is off it by a steady
amount). The judge records it without a change first and takes each case's per-cycle
noise from the watch's reference on that run, the unit the step sizes are given in; then
for each case and size a run records GOOD + 40 cycles with the step injected at a random
time within cycles GOOD + 3 .. GOOD + 8 (the truth stays here). Delay: the first event's
cycle less the cycle the step fell in; its cause is counted right when it is named first,
and in the last column also when it is among the alternatives the event lists. A slow ramp (the viscous friction rising by 0.1 of
its per-cycle noise a cycle), a burst of ten times the noise on one pressure channel for
three cycles, and NULL_HOURS of runs with nothing changing (each one hour, a fresh rig
per hour) complete the table.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/watch_rig.py records the runs

from model import load_parameters  # noqa: E402
from model.watch import Settings, watch_run  # noqa: E402
from tests.watch_rig import Burst, Change, GainStep, Recording, record, rig  # noqa: E402

PRESSURES = ("p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa")
AFTER_CYCLES = 40


@dataclass(frozen=True)
class Case:
    name: str
    mechanism: str
    parameter: str
    sign: float


CASES = (
    Case("C_v up", "viscous_friction", "c_v_nm_s_rad", +1.0),
    Case("motor leakage up", "motor_leakage", "eta_v_nominal", -1.0),
    Case("pre-charge down", "accumulator_precharge", "p_precharge_gauge_pa", -1.0),
    Case("rectifier drop", "rectifier_drop", "rectifier_drop_v", +1.0),
    Case("pressure gain up", "sensor_gain", "gain:", +1.0),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--null-hours", type=float, default=2.0)
    parser.add_argument("--good-cycles", type=int, default=60)
    args = parser.parse_args()
    settings = Settings(good_cycles=args.good_cycles)
    params = load_parameters()
    clock = time.perf_counter()
    rows: dict[tuple[str, float], list[tuple[float | None, bool, bool]]] = {}
    ramp: list[float | None] = []
    bursts: list[bool] = []
    for seed in range(1, args.seeds + 1):
        noise = _noise(params, seed, settings)
        rng = np.random.default_rng([seed, 2023])
        for case in CASES:
            for size in (1.0, 3.0):
                rows.setdefault((case.name, size), []).append(_step(params, seed, case, size, noise, rng, settings))
        ramp.append(_ramp(params, seed, noise, settings))
        bursts.append(_burst(params, seed, rng, settings))
        print(f"seed {seed} done ({time.perf_counter() - clock:.0f} s)", file=sys.stderr)
    null = _null(params, args.null_hours, settings)
    _print(rows, ramp, bursts, null, args, settings, time.perf_counter() - clock)


def _noise(params, seed: int, settings: Settings) -> dict[tuple[str, str], float]:
    run = record(Recording(seed, settings.good_cycles + 1.5), f"null-{seed}")
    ref = watch_run(params, run, settings).reference
    return {(d.mechanism, d.parameter): float(n) for d, n in zip(ref.directions, ref.noise_step)}


def _step(params, seed: int, case: Case, size: float, noise, rng: np.random.Generator,
          settings: Settings) -> tuple[float | None, bool, bool]:
    good = settings.good_cycles
    at_s = good + 3 + 5 * float(rng.random())
    duration = good + AFTER_CYCLES + 0.5
    if case.mechanism == "sensor_gain":
        channel = PRESSURES[int(rng.integers(len(PRESSURES)))]
        gain = size * noise[("sensor_gain", f"gain:{channel}")]
        spec = Recording(seed, duration, gains=[GainStep(at_s, channel, gain)])
    else:
        base = rig(seed).get(case.parameter, float(params[case.parameter]))
        delta = case.sign * size * noise[(case.mechanism, case.parameter)]
        spec = Recording(seed, duration, changes=[Change(at_s, {case.parameter: base + delta})])
        channel = None
    watched = watch_run(params, record(spec), settings)
    if not watched.events:
        return None, False, False
    first = watched.events[0]
    step_cycle = math.floor(at_s - 0.05)
    named = first.mechanism == case.mechanism and (channel is None or first.channel == channel)
    among = named or case.mechanism in first.alternatives
    return float(first.cycle - step_cycle), named, among


def _ramp(params, seed: int, noise, settings: Settings) -> float | None:
    good = settings.good_cycles
    base = rig(seed).get("c_v_nm_s_rad", float(params["c_v_nm_s_rad"]))
    per_cycle = 0.1 * noise[("viscous_friction", "c_v_nm_s_rad")]
    changes = [Change(good + 2 + j, {"c_v_nm_s_rad": base + per_cycle * (j + 1)}) for j in range(AFTER_CYCLES)]
    watched = watch_run(params, record(Recording(seed, good + AFTER_CYCLES + 0.5, changes=changes)), settings)
    return float(watched.events[0].cycle - (good + 1)) if watched.events else None


def _burst(params, seed: int, rng: np.random.Generator, settings: Settings) -> bool:
    """True when the burst stopped the run."""
    good = settings.good_cycles
    channel = PRESSURES[int(rng.integers(len(PRESSURES)))]
    spec = Recording(seed, good + 20.5, bursts=[Burst(good + 5.0, good + 8.0, channel, 10.0)])
    return watch_run(params, record(spec), settings).stopped


def _null(params, hours: float, settings: Settings) -> tuple[float, int, int]:
    """(hours watched, warnings, stops) over runs of one hour each with nothing changing."""
    watched_cycles, warnings, stops = 0, 0, 0
    seed = 100
    while watched_cycles < hours * 3600:
        left = hours * 3600 - watched_cycles
        length = min(3600.0, left)
        watched = watch_run(params, record(Recording(seed, settings.good_cycles + length + 0.5), f"null-{seed}"),
                            settings)
        watched_cycles += len(watched.steps)
        warnings += sum(e.action == "warn" for e in watched.events)
        stops += sum(e.action == "stop" for e in watched.events)
        seed += 1
        print(f"null: {watched_cycles / 3600:.2f} h, {warnings} warnings, {stops} stops", file=sys.stderr)
    return watched_cycles / 3600, warnings, stops


def _print(rows, ramp, bursts, null, args, settings: Settings, elapsed_s: float) -> None:
    print(f"watch bench: {args.seeds} seeds, {settings.good_cycles} good cycles, warn every "
          f"{settings.warn_hours} h, stop every {settings.stop_hours} h (mean time between false alarms)")
    print("| case | size (per-cycle noise) | detected | median delay (cycles) | max delay | cause ranked first "
          "| first or an alternative |")
    print("|---|---|---|---|---|---|---|")
    for (name, size), results in rows.items():
        delays = [d for d, _, _ in results if d is not None]
        named, among = sum(r[1] for r in results), sum(r[2] for r in results)
        median = f"{statistics.median(delays):.0f}" if delays else "-"
        worst = f"{max(delays):.0f}" if delays else "-"
        print(f"| {name} | {size:.0f}x | {len(delays)}/{len(results)} | {median} | {worst} | {named}/{len(results)} "
              f"| {among}/{len(results)} |")
    found = [d for d in ramp if d is not None]
    print(f"| C_v ramp, 0.1x per cycle | - | {len(found)}/{len(ramp)} | "
          f"{statistics.median(found) if found else '-'} | {max(found) if found else '-'} | - | - |")
    print(f"\nnoise burst (10x on one pressure channel, 3 cycles): {sum(bursts)}/{len(bursts)} runs stopped")
    hours, warnings, stops = null
    low, high = stats.poisson.ppf([0.025, 0.975], hours / settings.warn_hours)
    print(f"no change: {hours:.2f} h watched, {warnings} warnings (95 % interval of the target rate: "
          f"{low:.0f}-{high:.0f}), {stops} stops (expected {hours / settings.stop_hours:.2f})")
    print(f"({elapsed_s:.0f} s)")


if __name__ == "__main__":
    main()
