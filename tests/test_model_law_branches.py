"""What the channel kernel's generator reads from the component laws (model/law_branches.py):
the switches a law tests against 0 and a check valve's shut branch."""

from __future__ import annotations

from model import law_branches


def test_a_switch_is_a_parameter_the_law_or_its_helper_tests_against_zero():
    assert law_branches.switches("rotor", "friction_torque") == {"t_c"}
    assert law_branches.switches("generator", "rectifier_drop") == {"v_d"}  # through _drop_shape
    assert law_branches.switches("bulk_modulus", "effective_read") == {"gauge", "alpha"}
    assert law_branches.switches("cylinder", "force") == frozenset()


def test_a_constant_at_a_switch_is_decided_on_and_nothing_else():
    friction = "rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)[0] * omega"
    assert law_branches.switched(friction) == (
        "(rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w) if c.t_c != 0.0"
        " else rotor.friction_torque(omega, c.c_v, 0.0, c.omega_c, c.c_w))[0] * omega")
    per_sample = "rotor.friction_torque(omega, c.c_v, torque, c.omega_c, c.c_w)[0]"
    assert law_branches.switched(per_sample) == per_sample
    assert law_branches.switched("cylinder.force(p_cap_pa, p_rod_pa, c.a_cap, c.a_rod)") == \
        "cylinder.force(p_cap_pa, p_rod_pa, c.a_cap, c.a_rod)"


def test_a_valves_shut_branch_is_read_through_the_helper_over_the_rows_arguments():
    assert law_branches.shut_branch("_valve(p_cap - p_line, c)[0]") == (
        "check_valve.is_open(p_cap - p_line, c.p_cv)", "check_valve.shut_flow(p_cap - p_line, c.g_leak)")
    assert law_branches.shut_branch("_refill_valve(c.p_return - p_rod, c)[0]") == (
        "check_valve.is_open(c.p_return - p_rod, c.p_cv_in)", "check_valve.shut_flow(c.p_return - p_rod, c.g_leak)")
    assert law_branches.shut_branch("_valve(p_cap - p_line, c)[1]") is None  # the slope has no shut value read
    assert law_branches.shut_branch("rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)[0]") is None
    assert law_branches.shut_branch("accumulator.liquid_volume_and_slope(p_acc, c.v_c, c.p_pc, c.k_gas)[0]") is None


def test_a_helper_is_written_as_its_laws_call_where_that_has_a_switch_alone():
    beta = law_branches.switched("_beta(p_line, c)[0]")
    assert beta.startswith("(bulk_modulus.effective_read(p_line, c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air,"
                           " c.boes_gauge) if c.alpha != 0.0 else ")
    assert "c.boes_gauge != 0.0" in beta and "_beta" not in beta
    assert "if c.valve_progressive != 0.0" in law_branches.switched("_valve(p_cap - p_line, c)[0]")
    motor = "_motor(p_line - delivery_drop, omega, c)"  # two statements: not one law's call
    assert law_branches.switched(motor) == motor
    drop = "_hose_drop_on_delivery(q_cap_out_m3_s, q_rod_out_m3_s, c)"  # arithmetic, no law
    assert law_branches.switched(drop) == drop
