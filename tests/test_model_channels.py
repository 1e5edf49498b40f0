"""The table of derived channels (model/derived.py): what is generated from it is current,
and each output row holds the quantity its name says."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from daq.channels import CHANNEL_NAMES
from model import Experiment, Hold, RoadProfile, Sine, derived, law_branches, load_parameters, simulate
from model.components import check_valve, motor
from model.derived import (
    CHANNELS,
    DERIVED_NAMES,
    DOC_PATH,
    KERNEL_PATH,
    QUANTITIES,
    doc_with_tables,
    kernel_source,
)
from model.derived_kernel import CHUNK, N_CHANNELS, derive, derive_block
from model.rosenbrock import N_STATS, integrate
from model.simulator import DEFAULT_MAX_STEP_S, DEFAULT_RTOL
from model.solution import Solution
from model.system import (
    MODE_OFFLINE,
    N_STATES,
    STATE_NOMINALS,
    Y_CAP,
    Y_LINE,
    Y_ROD,
    _refill_valve,
    _valve,
    build_constants,
    initial_state,
)
from model.window_sums import WindowSums, _weights

UNIT_SUFFIX = {"Pa": "_pa", "W": "_w", "m3/s": "_m3_s", "m3": "_m3", "N": "_n", "N*m": "_nm", "V": "_v",
               "A": "_a", "rad/s": "_rad_s"}


def test_generated_kernel_is_current():
    assert KERNEL_PATH.read_text() == kernel_source(), "model/derived.py changed: run `regen channels`"


def test_docs_channel_table_is_current():
    doc = DOC_PATH.read_text()
    assert doc_with_tables(doc) == doc, "model/derived.py or model/system.py's constants changed: run `regen channels`"
    for name in DERIVED_NAMES:
        assert f"| `{name}` |" in doc


def test_the_block_computes_a_tuple_once_per_sample():
    """The motor's state, a tuple whose elements are Q_m and the motor's drop, in one call
    per sample of the block's loops (not one per element), filling both elements' rows."""
    block = kernel_source().split("def _derive_block")[1]
    assert block.count("_motor(") == 1
    assert {i: q.name for i, q in derived._elements_of_tuples()["motor_state"]} == {0: "q_m", 3: "dp_m"}
    assert "q_m[k - k0] = motor_state[0]" in block and "dp_m[k - k0] = motor_state[3]" in block


def test_a_tuple_may_be_used_only_by_its_element_quantities(monkeypatch):
    """A tuple's element inside a larger expression would be left without a row: refused."""
    q_m = next(q for q in QUANTITIES if q.name == "q_m")
    monkeypatch.setattr(derived, "QUANTITIES", (*QUANTITIES, dataclasses.replace(q_m, name="twice_q_m",
                                                                                expression="2.0 * motor_state[0]")))
    with pytest.raises(ValueError, match="twice_q_m: a tuple's element must be a quantity of its own"):
        derived._elements_of_tuples()


def _integrated(t: np.ndarray) -> tuple:
    """The paper's rig under a 1 Hz, 25 mm sine (20 ohm, 0.32 L) at the times t: its
    constants, the excitation (x, v, a) and the states, one row per state."""
    x, v, a = Sine(1.0, 0.025).sample(t)
    c = build_constants(load_parameters(), 0.32, 20.0)
    states = np.empty((N_STATES, t.size))
    states[:, 0] = initial_state(c)
    integrate(initial_state(c), 0.0, t[1], x, v, a, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S, STATE_NOMINALS,
              states, np.zeros(N_STATS, dtype=np.int64))
    return c, (x, v, a), states


def test_a_valve_shut_over_a_chunk_takes_its_shut_branch_and_the_same_flow():
    """Over a run whose chunks include valves shut throughout and valves open at some
    sample (each valve both), the block's flows are the valve law's at each sample's
    pressures (the block's own, numpy's exp), bit for bit."""
    t = np.arange(12_001) / 10_000.0
    c, (x, v, a), states = _integrated(t)
    pressures = {name: np.exp(states[row]) for name, row in (("p_cap", Y_CAP), ("p_rod", Y_ROD), ("p_line", Y_LINE))}
    block = np.empty((N_CHANNELS, t.size))
    derive_block(states, x, v, c, block)
    valves = [q for q in CHANNELS if law_branches.shut_branch(q.expression) is not None]
    assert [q.name for q in valves] == ["q_cap_out_m3_s", "q_rod_out_m3_s", "q_cap_in_m3_s", "q_rod_in_m3_s"]
    for q in valves:
        # the test over every sample, by numpy (the valve's own functions, uncompiled)
        test = law_branches.shut_branch(q.expression)[0]  # type: ignore[index]
        opens = eval(test, {"c": c, "check_valve": SimpleNamespace(is_open=check_valve.is_open.py_func), **pressures})
        chunks_open = [bool(opens[start:start + CHUNK].any()) for start in range(0, t.size, CHUNK)]
        assert any(chunks_open) and not all(chunks_open), q.name
        law = eval(f"lambda c, p_cap, p_rod, p_line: {q.expression}", {"_valve": _valve, "_refill_valve": _refill_valve})
        expected = [law(c, *sample) for sample in zip(pressures["p_cap"], pressures["p_rod"], pressures["p_line"])]
        assert np.array_equal(block[DERIVED_NAMES.index(q.name)], expected), q.name


def test_names_are_unique_and_carry_their_unit():
    names = [q.name for q in QUANTITIES]
    assert len(names) == len(set(names))
    for q in CHANNELS:
        assert q.name.endswith(UNIT_SUFFIX[q.unit]), q.name
        assert q.description


def test_every_measured_channel_is_modelled():
    assert set(CHANNEL_NAMES) <= {*DERIVED_NAMES, "displacement_m", "velocity_m_s"}


@pytest.fixture(scope="module")
def coupled():
    return simulate(load_parameters(), Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 1.0), 2000.0)


def test_rows_hold_what_their_names_say(coupled):
    """Relations between channels that hold only if each row is the quantity named."""
    ch = coupled.channels
    c = coupled.constants
    assert np.allclose(ch["power_reg_w"], ch["current_a"] ** 2 * c.r_load)
    assert np.allclose(ch["voltage_v"], ch["current_a"] * c.r_load)
    assert np.allclose(ch["emf_v"], c.k_v * ch["speed_rad_s"])
    assert np.allclose(ch["q_leak_m3_s"], ch["q_motor_m3_s"] - ch["q_motor_geometric_m3_s"])
    assert np.allclose(ch["q_motor_geometric_m3_s"], c.d_m * ch["speed_rad_s"] / (2 * math.pi))
    assert np.allclose(ch["p_acc_pa"] - ch["p_motor_pa"], c.r_p * ch["q_motor_m3_s"])
    dp = ch["p_motor_pa"] - ch["p_motor_out_pa"]
    assert np.allclose(ch["torque_motor_nm"], motor.motor_torque(dp, c.d_m, c.eta_m), rtol=1e-9, atol=1e-9)
    assert np.allclose(ch["force_n"], ch["p_cap_pa"] * c.a_cap - ch["p_rod_pa"] * c.a_rod)
    assert np.allclose(ch["power_in_w"], ch["force_n"] * ch["velocity_m_s"])
    assert np.allclose(ch["loss_hose_w"], c.r_p * ch["q_motor_m3_s"] ** 2)
    assert ch["p_cap_pa"].max() > 1e6 and ch["speed_rad_s"].max() > 10.0  # the run is not at rest


def test_offline_setup_blanks_the_hydraulics_by_flag():
    sol = simulate(load_parameters(), Experiment("offline_generator", Hold(), 20.0, 0.32, 0.2,
                                                 drive_speed_rad_s=60.0), 2000.0)
    for q in CHANNELS:
        values = sol.channels[q.name]
        if q.offline is None:
            assert np.all(np.isfinite(values)), q.name
        elif q.offline == "0.0":
            assert np.all(values == 0.0), q.name
        else:
            assert np.all(np.isnan(values)), q.name
    assert sol.channels["speed_rad_s"][-1] == pytest.approx(60.0)
    assert sol.channels["power_reg_w"][-1] > 0.0


@pytest.mark.parametrize("conditions", [
    {},  # the paper's model at 20 ohm
    {"t_c": 0.05, "v_d": 0.7, "alpha": 0.01},  # the extensions' branches: Coulomb friction, rectifier, air
    {"valve_progressive": 0.5, "boes_gauge": 1.0},  # the structural variants' switches in the valves' and beta's laws
    {"r_load": math.inf, "load_connected": 0.0},  # open circuit
    {"mode": 1.0, "drive_speed": 50.0},  # offline: the hydraulics disconnected
])
def test_the_block_gives_each_samples_channels(conditions):
    """A block's channels (its pressures by numpy's vectorised exp, each quantity in a
    vectorised loop over a chunk, the constants' choices made once per chunk) are those
    of the straightforward pass, sample by sample, to round-off, in every configuration,
    over a block that is not a whole number of chunks."""
    t = np.arange(2001) / 2000.0
    c, (x, v, a), channel_major = _integrated(t)
    states = np.ascontiguousarray(channel_major.T)  # row-major, for derive
    c = c._replace(**conditions)
    assert (c.mode == MODE_OFFLINE) == ("mode" in conditions)
    reference = np.empty((N_CHANNELS, t.size))
    derive(states, x, v, c, reference)
    block = np.empty((N_CHANNELS, t.size))
    derive_block(channel_major, x, v, c, block)  # uses it up
    assert t.size % CHUNK != 0
    for name, expected, got in zip(DERIVED_NAMES, reference, block):
        assert np.array_equal(np.isnan(got), np.isnan(expected)), name
        scale = max(np.nanmax(np.abs(expected), initial=0.0), 1e-300)
        assert np.nanmax(np.abs(got - expected), initial=0.0) <= 1e-12 * scale, name
    assert states[:, 0].max() > math.log(1e6)  # the run is not at rest


def _leaves(summary: dict, prefix: str = "") -> dict[str, float]:
    out = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out |= _leaves(value, f"{prefix}{key}.")
        elif isinstance(value, list):
            out |= {f"{prefix}{key}[{i}]": float(v) for i, v in enumerate(value)}
        else:
            out[prefix + key] = float(value)
    return out


def assert_same_summary(got: dict, expected: dict) -> None:
    """Equal to round-off: each value to 1e-12 of its own size, the audit's residual
    (a difference of works some 1e4 times its size) to 1e-12 of the input work; NaN
    where the other is."""
    got, expected = _leaves(got), _leaves(expected)
    assert got.keys() == expected.keys()
    input_j = abs(expected["energy_audit.input_j"])
    for name, value in expected.items():
        if math.isnan(value):
            assert math.isnan(got[name]), name
            continue
        scale = input_j if "residual" in name or "balance_error" in name else abs(value)
        if name.endswith("balance_error"):
            scale = 1.0
        assert abs(got[name] - value) <= 1e-12 * scale + 1e-300, (name, got[name], value)


@pytest.mark.parametrize("conditions", [
    {},
    {"t_c": 0.05, "v_d": 0.7, "alpha": 0.01},
    {"r_load": math.inf, "load_connected": 0.0},
    {"mode": 1.0, "drive_speed": 50.0},
])
def test_the_summary_taken_with_the_channels_is_the_one_from_them(conditions):
    """The summary's sums, taken chunk by chunk in the channel pass (model/window_sums.py),
    give the summary that the stored channels give (Solution.summary without them: the
    per-channel integrals, peaks and energy audit), to round-off, in every configuration;
    the window starting inside a chunk and the block ending inside one."""
    fs_hz = 2000.0
    t = np.arange(6001) / fs_hz
    params = load_parameters()
    c, (x, v, a), states = _integrated(t)
    c = c._replace(**conditions)

    def solution(sums: WindowSums | None) -> Solution:
        derived = np.empty((N_CHANNELS, t.size))
        derive_block(states.copy(), x, v, c, derived, sums)
        channels = {**dict(zip(DERIVED_NAMES, derived)), "displacement_m": x, "velocity_m_s": v}
        return Solution(time_s=t, channels=channels, conditions={}, constants=c, j_t=params["j_t_kg_m2"],
                        l_in=params["l_in_h"], period_s=1.0, window_sums=sums)

    start = solution(None).window().start
    assert start % CHUNK != 0 and t.size % CHUNK != 0
    fused = solution(WindowSums(t, start))
    from_channels = solution(None)
    assert fused.window_sums is not None and fused.window_sums.start == fused.window().start  # summary() takes them
    assert_same_summary(fused.summary(), from_channels.summary())
    assert_same_summary(fused.summary(cycles=2), from_channels.summary(cycles=2))  # another window: from the channels
    assert fused.summary()["peak_speed_rad_s"] > 1.0  # the run is not at rest


def test_the_sums_weights_are_the_trapezoid_rules_at_every_window_and_chunk():
    """Each sample's weight, the interval before it plus the one after, one side alone at
    the window's first sample and the axis's last, for every window, chunk and axis of up
    to 6 samples (uneven spacing, drawn at random, seeded)."""
    u = np.uint64
    for size in range(1, 7):
        axis = np.cumsum(np.random.default_rng(size).uniform(0.5, 1.5, size))
        last = size - 1
        for start in range(size):
            for first in range(start, size):
                for end in range(first + 1, size + 1):
                    expected = [axis[min(k + 1, last)] - axis[max(k, start + 1) - 1] for k in range(first, end)]
                    assert list(_weights(axis, u(first), u(end), u(start))) == expected, (size, start, first, end)


def test_simulate_takes_the_summary_with_the_channels(coupled):
    """simulate() takes its summary's sums with the channels, over the window summary()
    reports: the last whole cycles of a periodic run, the whole of one shorter than a
    cycle, the second half of a road run."""
    params = load_parameters()
    road = simulate(params, Experiment("road", RoadProfile("C", 20.0, 0), 20.0, 0.32, 1.0), 2000.0)
    short = simulate(params, Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 0.3), 2000.0)
    assert short.window() == slice(0, short.time_s.size)
    for sol in (coupled, road, short):
        assert sol.window_sums is not None and sol.window_sums.start == sol.window().start
        assert_same_summary(sol.summary(), dataclasses.replace(sol, window_sums=None).summary())
    assert road.window().start == road.time_s.size // 2
