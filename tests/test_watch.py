"""The watch (model/watch/): its thresholds give the false alarms they were set for, its
CUSUMs find a shift along a cause's signature soon and name the cause, on synthetic
cycles whose truth the detector never sees; and on the simulated rig (slow): steps of the
issue's causes named, a noise burst that stops nothing, runs with nothing changing."""

from __future__ import annotations

import numpy as np
import pytest

from model import load_parameters
from model.watch import Detector, Settings, watch_run
from model.watch.reference import reference_of
from model.watch.signatures import Direction
from tests.watch_rig import Burst, Change, GainStep, Recording, record, rig

CHANNELS = ("a_pa", "b_v")
D = 10
DIRECTIONS = (Direction("one", "p1", 1.0), Direction("two", "p2", 1.0), Direction("three", "p3", 1.0))


def _synthetic(seed: int):
    """Correlated Gaussian cycle features (a random covariance), random signatures."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(D, D))
    chol = np.linalg.cholesky(a @ a.T / D + 0.1 * np.eye(D))
    signatures = rng.normal(size=(len(DIRECTIONS), D))
    return rng, chol, signatures


def _detector(rng, chol, signatures, settings: Settings) -> Detector:
    good = (chol @ rng.normal(size=(D, settings.good_cycles))).T + 5.0  # a steady bias: the model is off
    ref = reference_of(good, signatures, DIRECTIONS, CHANNELS, {c: 1.0 for c in CHANNELS}, 1.0, settings)
    return Detector(ref)


def test_warnings_come_about_as_often_as_their_target_when_nothing_changes():
    rng, chol, signatures = _synthetic(10)
    settings = Settings(good_cycles=60, warn_hours=0.05, stop_hours=100.0)   # a warning every 180 cycles
    detector = _detector(rng, chol, signatures, settings)
    cycles = 6_000
    noise = (chol @ rng.normal(size=(D, cycles))).T + 5.0
    warnings = sum(e.action == "warn" for k in range(cycles) for e in detector.update(k, noise[k]).events)
    assert not detector.stopped
    expected = cycles / 180
    assert 0.25 * expected <= warnings <= 3.0 * expected, (warnings, expected)


@pytest.mark.parametrize("which", [0, 2])
def test_a_step_along_a_signature_is_found_soon_named_and_dated(which):
    rng, chol, signatures = _synthetic(11 + which)
    detector = _detector(rng, chol, signatures, Settings(good_cycles=60))
    ref = detector.reference
    size = 3.0 * ref.noise_step[which]
    step_at = 60 + int(rng.integers(5, 15))
    events = []
    for k in range(60, step_at + 40):
        f = chol @ rng.normal(size=D) + 5.0 + (size * signatures[which] if k >= step_at else 0.0)
        events += detector.update(k, f).events
        if events:
            break
    assert events, "a 3x step went unnoticed for 40 cycles"
    first = events[0]
    assert first.mechanism == DIRECTIONS[which].mechanism
    assert step_at <= first.cycle <= step_at + 10
    assert abs(first.onset_cycle - step_at) <= 5


def test_a_departure_there_from_the_first_watched_cycle_is_dated_there_not_at_cycle_0():
    """A CUSUM that grows from the first cycle watched on (the change already there, no noise
    to bring it back to 0) dates its onset at that cycle, not inside the good cycles."""
    rng, chol, signatures = _synthetic(17)
    detector = _detector(rng, chol, signatures, Settings(good_cycles=60))
    first_watched = 60 + int(rng.integers(1, 30))
    departed = detector.reference.whitening.mean + 2.0 * detector.reference.noise_step[0] * signatures[0]
    events = []
    for k in range(first_watched, first_watched + 40):
        events += detector.update(k, departed).events
        if events:
            break
    assert events and events[0].statistic.startswith("cusum"), events[:1]
    assert events[0].onset_cycle == first_watched, (first_watched, events[0])


def test_good_cycles_still_settling_are_left_out_of_the_reference():
    rng, chol, signatures = _synthetic(23)
    settings = Settings(good_cycles=60)
    good = (chol @ rng.normal(size=(D, settings.good_cycles))).T + 5.0
    settling = int(rng.integers(1, 4))  # the first cycles of a run from rest, far out
    transient = good.copy()
    transient[:settling] += rng.uniform(20.0, 100.0) * np.abs(chol).sum(axis=1)
    steady = reference_of(good, signatures, DIRECTIONS, CHANNELS, {c: 1.0 for c in CHANNELS}, 1.0, settings)
    started = reference_of(transient, signatures, DIRECTIONS, CHANNELS, {c: 1.0 for c in CHANNELS}, 1.0, settings)
    assert steady.settling == () and started.settling == tuple(range(settling))
    assert 0.5 < started.warn.chi_squared / steady.warn.chi_squared < 2.0


def test_settings_refuse_a_stop_more_often_than_a_warning():
    with pytest.raises(ValueError, match="warn_hours"):
        Settings(warn_hours=2.0, stop_hours=1.0)
    with pytest.raises(ValueError, match="good_cycles"):
        Settings(good_cycles=4)


SLOW_GOOD = 60
CASES = (("viscous_friction", "c_v_nm_s_rad", +1.0), ("motor_leakage", "eta_v_nominal", -1.0),
         ("accumulator_precharge", "p_precharge_gauge_pa", -1.0), ("rectifier_drop", "rectifier_drop_v", +1.0))


@pytest.fixture(scope="module")
def noise_steps():
    """The judge's unit: each cause's per-cycle noise, from the watch on the same rig unchanged."""
    ref = watch_run(load_parameters(), record(Recording(4, SLOW_GOOD + 1.5)), Settings(good_cycles=SLOW_GOOD)).reference
    return {(d.mechanism, d.parameter): float(n) for d, n in zip(ref.directions, ref.noise_step)}


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_step_of_three_times_its_noise_on_the_rig_is_named_within_ten_cycles(case, noise_steps):
    mechanism, parameter, sign = case
    rng = np.random.default_rng([4, len(parameter)])
    at_s = SLOW_GOOD + 3 + 5 * float(rng.random())
    base = rig(4).get(parameter, float(load_parameters()[parameter]))
    change = Change(at_s, {parameter: base + sign * 3.0 * noise_steps[(mechanism, parameter)]})
    watched = watch_run(load_parameters(), record(Recording(4, SLOW_GOOD + 20.5, changes=[change])),
                        Settings(good_cycles=SLOW_GOOD))
    assert watched.events, "no event"
    first = watched.events[0]
    assert mechanism == first.mechanism or mechanism in first.alternatives  # C_v: confounded (docs/watch.md)
    assert 0 <= first.cycle - int(at_s - 0.05) <= 10


@pytest.mark.slow
def test_a_pressure_gain_step_names_the_sensor(noise_steps):
    gain = 3.0 * noise_steps[("sensor_gain", "gain:p_motor_pa")]
    watched = watch_run(load_parameters(), record(Recording(4, SLOW_GOOD + 20.5, gains=[
        GainStep(SLOW_GOOD + 4.4, "p_motor_pa", gain)])), Settings(good_cycles=SLOW_GOOD))
    assert watched.events and watched.events[0].mechanism == "sensor_gain"
    assert watched.events[0].channel == "p_motor_pa"


@pytest.mark.slow
def test_a_noise_burst_alone_stops_nothing():
    spec = Recording(5, SLOW_GOOD + 20.5, bursts=[Burst(SLOW_GOOD + 4.0, SLOW_GOOD + 8.0, "p_rod_pa", 10.0)])
    watched = watch_run(load_parameters(), record(spec), Settings(good_cycles=SLOW_GOOD))
    assert not watched.stopped
    assert set(watched.noisy) >= {SLOW_GOOD + 4, SLOW_GOOD + 6}


@pytest.mark.slow
def test_runs_with_nothing_changing_do_not_stop():
    params, settings = load_parameters(), Settings(good_cycles=SLOW_GOOD)
    watched = [watch_run(params, record(Recording(seed, SLOW_GOOD + 300.5)), settings) for seed in (31, 32, 33)]
    assert not any(w.stopped for w in watched)
    assert sum(len(w.events) for w in watched) <= 2
