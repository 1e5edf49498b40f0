"""The table of the kernel's constants (model/constants_table.py): every field of
model/system.py's Constants with its unit, its formula over the parameter set's names,
and a formula that computes what build_constants does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import constants_table, load_parameters
from model.components import motor
from model.system import MODE_COUPLED, MODE_OFFLINE, Constants, build_constants


def test_every_constant_has_a_unit_a_formula_and_a_meaning():
    table = constants_table.constants()
    assert tuple(row.field for row in table) == tuple(f for f in Constants._fields if f not in constants_table.NAMED_AS_SET)
    assert all(row.unit and row.formula and row.meaning and row.parameters for row in table)


def test_a_formula_reads_the_parameter_sets_names_and_the_runs_conditions_alone():
    known = set(load_parameters()) | set(constants_table.RUN_CONDITIONS)
    read = {name for row in constants_table.constants() for name in row.parameters}
    assert read <= known, read - known
    assert {"p_cv_refill_pa", "sigma_m2_s", "accumulator_l", "load_ohm"} <= read


@pytest.mark.parametrize(("seed", "conditions"), list(enumerate([(0.32, 20.0, None), (0.16, None, None), (0.5, 11.0, 60.0)])))
def test_the_formulas_compute_build_constants_at_drawn_parameters(seed, conditions):
    """Each formula, evaluated at parameter values drawn at random (within 10 % of the
    set's, inside its range) and the run's conditions, is build_constants' field to the bit."""
    rng = np.random.default_rng(seed)
    params = load_parameters()
    drawn = {}
    for name, parameter in params.parameters.items():
        low, high = sorted((0.9 * parameter.value, 1.1 * parameter.value))
        drawn[name] = rng.uniform(max(low, parameter.min if parameter.min is not None else low),
                                  min(high, parameter.max if parameter.max is not None else high))
    params = params.with_values(drawn)
    accumulator_l, load_ohm, drive = conditions
    c = build_constants(params, accumulator_l, load_ohm, drive)
    names = {**params.values(), "accumulator_l": accumulator_l, "load_ohm": load_ohm, "drive_speed_rad_s": drive,
             "math": math, "motor": motor, "MODE_COUPLED": MODE_COUPLED, "MODE_OFFLINE": MODE_OFFLINE}
    for row in constants_table.constants():
        assert eval(row.formula, {}, names) == getattr(c, row.field), row.field  # noqa: S307


def test_a_constant_without_its_unit_is_named(tmp_path, monkeypatch):
    source = constants_table.SYSTEM_PATH.read_text()
    broken = tmp_path / "system.py"
    broken.write_text(source.replace('"""Pa: the refill check valves', '"""the refill check valves', 1))
    monkeypatch.setattr(constants_table, "SYSTEM_PATH", broken)
    with pytest.raises(ValueError, match="Constants.p_cv_in"):
        constants_table.constants()
