"""The residuals of the balances the model writes, computed from measured signals alone,
and the candidate terms a missing effect could add to them.

Each balance is evaluated with the measured pressures, speed, current and displacement in
place of the model's states, and the model's parameters (with any extension already
selected); what is left is what the model's equations do not account for:

    rotor (Eqs 24-26):
        r = T_m - k_T I - T_rf - J_t domega/dt                                  (N m)
        T_m = D_m eta_m dp / (2 pi), dp = P_line - R_p Q_m - P_r - p0 - r Q_m (Eqs 17-24)
        (R_p on Q_cout + Q_rout instead where hose_loss_on_delivery = 1, Eq 23 as printed)
        T_rf = C_v omega + T_c tanh(omega / omega_c) + c_w omega |omega|
    generator_circuit (Eq 29), runs with a load:
        r = k_V omega - (R_in + R_L) I - V_d tanh(I / I_d) - L_in dI/dt         (V)
    motor_node (Eqs 10-17), the hose with the accumulator behind its port:
        r = Q_del - Q_m - (V_T / beta(P_line) + C_acc(P_line)) dP_line/dt       (m3/s)
        V_T = V_l (+ the accumulator's liquid V_f where node_includes_accumulator_liquid = 1)
        Q_del = sum over chambers delivering (P_ch > P_line) of A v_ch - V_ch / beta(P_ch) dP_ch/dt
                + g (P_r - P_ch) (its closed inlet valve leaking back), and of the outlet
                valve's leakage g (P_ch - P_line) over the others                   (Eqs 8-11)

Every law and balance is the simulator's own function (model/system.py's `_beta`, `_motor`,
`_node_volume`, `_hose_drop_on_delivery`; the balances ``rotor.torque_balance``,
``generator.circuit_balance`` and ``chamber.volume_balance``, which the right-hand side solves
for the rates), evaluated sample by sample on the measured signals, so the residuals are the
simulator's equations.

The candidate terms (``TERMS``) include the balance's own terms, those it is built from
(``Term.calibrates``: i, omega and domega/dt in the rotor are k_T, C_v and J_t). In the
rotor the regression may only correct their nominal coefficients, by a bounded amount
(``calibration_scales``, model/diagnosis/sparse.py), so that it cannot rebuild the
residual out of the terms it was computed from. The rotor's motor torque dp is not a candidate: every part of the rotor
balance is a term with one coefficient over all runs, and a balance scaled by any factor
is the same balance, so free coefficients on all of them fit the residual exactly by
cancelling the nominal balance (coefficients -k_T, -C_v, -J_t, D_m eta_m / 2 pi: the
measurement noise, and any missing term, explained by "every parameter is zero"). Holding
D_m eta_m / 2 pi fixes that scale; a torque-scale error shows as the same relative
correction of k_T, C_v and J_t. The circuit's R_in + R_L changes with the load, the motor
node's compliance with the pressure: neither can be rebuilt by one coefficient per term,
and their calibration terms stay free.

The accumulator's port drop (Eq 15, ~0.01 bar at rated flow) is neglected, so its gas
side is taken at the line pressure. Where the line pressure is within ``PRECHARGE_GUARD_PA``
of the pre-charge, the motor-node balance is left out (and ``GUARD_S`` either side, the
band filter's reach): the gas compliance switches on within 0.2 bar there, so a few
hundredths of a bar of measurement noise make the compliance, and the balance, wrong.
It is also left out where the line is less than ``NODE_MIN_DRIVE_PA`` above the return
pressure (a rig at rest or coasting down between runs): there every check valve sits
near its cracking pressure and which chamber delivers is not decided by the signals.

Signals are smoothed (zero-phase, ``SMOOTH_HZ``) before differentiating; the displacement
is differentiated as for driving the model (model/differentiate.py). Every balance holds
sample by sample, so the residual and every term are then low-passed by the same linear,
zero-phase filter (``BAND_HZ``) and decimated to twice that rate, which leaves samples
close to independent for the regression (model/diagnosis/sparse.py) and removes the
derivatives' noise without biasing the balance.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from model import added_kernel
from model.added_mechanisms import added_mechanisms
from model.comparison.measured_run import MeasuredRun
from model.compiled import jit
from model.components import accumulator, bulk_modulus, chamber, check_valve, cylinder, generator, motor, rotor
from model.differentiate import smooth_derivatives
from model.parameters import ParameterSet
from model.system import (
    Constants,
    _beta,
    _hose_drop_on_delivery,
    _motor,
    _node_volume,
    build_constants,
    resisting_torque,
)

SMOOTH_HZ = 1000.0
BAND_HZ = 20.0
EDGE_S = 0.1
PRECHARGE_GUARD_PA = 1.0e5
NODE_MIN_DRIVE_PA = 3.0e5
GUARD_S = 0.1
PRECHARGE_STEP = 0.25
"""The pre-charge terms are secants over a quarter of the pre-charge, not tangents: the
gas compliance switches on at the pre-charge, so a tangent sees only that edge."""

BALANCE_UNITS = {"rotor": "N*m", "generator_circuit": "V", "motor_node": "m3/s"}
NEEDS = {
    "rotor": ("p_acc_pa", "speed_rad_s"),
    "generator_circuit": ("speed_rad_s", "current_a"),
    "motor_node": ("p_cap_pa", "p_rod_pa", "p_acc_pa", "speed_rad_s"),
}


@dataclass(frozen=True)
class Term:
    """A candidate term of a balance residual."""

    name: str
    unit: str
    calibrates: str = ""
    """The nominal parameter this term's coefficient would correct, if it is one: a term the
    balance is built from (its own calibration term), whose coefficient in the regression is
    a correction of that parameter (bounded in the rotor: model/diagnosis/sparse.py)."""


TERMS: dict[str, tuple[Term, ...]] = {
    "rotor": (
        Term("sign(omega)", "1"), Term("1", "1"), Term("omega", "rad/s", "c_v_nm_s_rad"),
        Term("omega*|omega|", "rad2/s2"), Term("omega^2", "rad2/s2"), Term("q_motor", "m3/s"),
        Term("i", "A", "k_t"), Term("sign(i)", "1"),
        Term("domega/dt", "rad/s2", "j_t_kg_m2"),
        *(Term(m.id, f"N*m per {m.parameters[0].unit}") for m in added_mechanisms()),
    ),
    "generator_circuit": (
        Term("sign(i)", "1"), Term("1", "1"), Term("i", "A", "r_in_ohm"), Term("omega", "rad/s", "k_v"),
        Term("omega*|omega|", "rad2/s2"), Term("i*|i|", "A2"), Term("di/dt", "A/s", "l_in_h"),
    ),
    "motor_node": (
        Term("omega*dp", "rad*Pa/s"), Term("precharge-*dp/dt", "m3/(s*Pa)"),
        Term("precharge+*dp/dt", "m3/(s*Pa)"), Term("air*dp/dt", "m3/s"), Term("gas*dp/dt", "m3/s"),
        Term("1", "1"), Term("dp", "Pa", "eta_v_nominal"), Term("omega", "rad/s", "d_m_m3_rev"),
        Term("q_motor", "m3/s"), Term("dp^2", "Pa2"), Term("dp/dt", "Pa/s"), Term("q_cylinder", "m3/s"),
    ),
}


@dataclass(frozen=True)
class BalanceData:
    """One balance of one run: residual and candidate terms, filtered and decimated."""

    run_id: str
    balance: str
    residual: np.ndarray
    terms: dict[str, np.ndarray]
    flux_rms: float
    """RMS of the balance's main flux (motor torque, EMF, motor flow): its scale."""
    calibration_scale: Mapping[str, float] = field(default_factory=dict)
    """Each bounded calibration term's nominal coefficient in this residual, in absolute
    value (the parameter it corrects, in the coefficient's unit: k_T for i in the rotor
    balance): the size its correction is bounded by. Empty: no bounds."""


def balance_data(run: MeasuredRun, params: ParameterSet, skews_s: Mapping[str, float] | None = None) -> list[BalanceData]:
    """Every balance this run's channels allow, under params (skews corrected first)."""
    s = _Signals(run, skews_s or {})
    c = build_constants(params, run.accumulator_l, run.load_ohm)
    out = []
    for balance, needed in NEEDS.items():
        if not all(n in run.channels for n in needed):
            continue
        if balance == "generator_circuit" and run.load_ohm is None:
            continue
        residual, terms, flux, valid = _BUILDERS[balance](s, c)
        use = s.decimated_mask(valid)
        out.append(BalanceData(run.run_id, balance, s.band(residual)[use],
                               {name: s.band(v)[use] for name, v in terms.items()}, float(np.sqrt(np.mean(flux ** 2))),
                               calibration_scales(balance, c)))
    return out


def calibration_scales(balance: str, c: Constants) -> dict[str, float]:
    """|nominal coefficient| of each of the balance's calibration terms (``Term.calibrates``)
    in its residual as built under the constants c: the rotor's only. The rotor's residual
    lies in the span of its terms, so free coefficients rebuild it; the circuit's R_in + R_L
    changes with the load and the node's compliance with the pressure, so neither can be
    rebuilt, and their calibration terms stay free to take up what those balances do not
    close (the motor node's 2 % of the motor flow)."""
    if balance != "rotor":
        return {}
    return {"i": abs(c.k_t), "omega": abs(c.c_v), "domega/dt": abs(c.j_t)}  # Eqs 25-26


class _Signals:
    """Smoothed measured signals on the run's uniform grid, and the band filter."""

    def __init__(self, run: MeasuredRun, skews_s: Mapping[str, float]):
        fs = run.sample_rate_hz
        self.fs = fs
        t, x = run.uniform_displacement()
        self.x, self.v, _ = smooth_derivatives(x, fs)
        # at most 0.4 of the sample rate: a 1 kHz recording is smoothed at 400 Hz
        self._sos_smooth = signal.butter(2, min(SMOOTH_HZ, 0.4 * fs) / (0.5 * fs), output="sos")
        self._sos_band = signal.butter(4, BAND_HZ / (0.5 * fs), output="sos")
        seq = run.sequence()
        self.values, self.rates = {}, {}
        for name in NEEDS["motor_node"] + ("current_a", "p_motor_pa"):
            if name in run.channels:
                y = _on_grid(seq / fs + skews_s.get(name, 0.0), run.channels[name], t)
                smooth = signal.sosfiltfilt(self._sos_smooth, y)
                self.values[name] = smooth
                self.rates[name] = np.gradient(smooth, 1.0 / fs)
        edge = int(EDGE_S * fs)
        self._keep = slice(edge, t.size - edge, max(1, int(round(fs / (2 * BAND_HZ)))))

    def band(self, y: np.ndarray) -> np.ndarray:
        return signal.sosfiltfilt(self._sos_band, y)[self._keep]

    def decimated_mask(self, valid: np.ndarray) -> np.ndarray:
        """Decimated samples at least GUARD_S away from any invalid one."""
        reach = int(GUARD_S * self.fs)
        bad = np.convolve((~valid).astype(float), np.ones(2 * reach + 1), mode="same") > 0
        return ~bad[self._keep]

    def abs_pressure(self, name: str, c: Constants) -> np.ndarray:
        return self.values[name] + c.p_atm


def _on_grid(t_measured: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    return np.interp(t, t_measured[ok], v[ok])


def _rotor(s: _Signals, c: Constants) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Eqs 24-26 from measured line pressure, speed and current."""
    omega, domega = s.values["speed_rad_s"], s.rates["speed_rad_s"]
    current = s.values.get("current_a", np.zeros_like(omega)) if c.load_connected else np.zeros_like(omega)
    q_m, dp = _motor_flow(s.abs_pressure("p_acc_pa", c) - _measured_delivery_drop(s, c), omega, c)
    residual, t_m = _torque_balance(dp, omega, domega, current, c)
    terms: dict[str, np.ndarray] = {
        "sign(omega)": np.tanh(omega / c.omega_c), "1": np.ones_like(omega), "omega": omega,
        "omega*|omega|": omega * np.abs(omega), "omega^2": omega * omega, "q_motor": q_m,
        "i": current, "sign(i)": np.tanh(current / c.i_d), "domega/dt": domega,
    }
    terms.update(zip((m.id for m in added_mechanisms()), added_kernel.rotor_columns(omega, c.added)))
    return residual, terms, t_m, np.ones(omega.size, bool)


def _generator(s: _Signals, c: Constants) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Eq 29 from measured speed and current."""
    omega = s.values["speed_rad_s"]
    current, di = s.values["current_a"], s.rates["current_a"]
    residual = _circuit_balance(omega, current, di, c)
    terms = {
        "sign(i)": np.tanh(current / c.i_d), "1": np.ones_like(omega), "i": current, "omega": omega,
        "omega*|omega|": omega * np.abs(omega), "i*|i|": current * np.abs(current), "di/dt": di,
    }
    return residual, terms, c.k_v * omega, np.ones(omega.size, bool)


def _node(s: _Signals, c: Constants) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Eqs 10-17 from measured chamber and line pressures, speed and displacement."""
    p_line, dp_line = s.abs_pressure("p_acc_pa", c), s.rates["p_acc_pa"]
    omega = s.values["speed_rad_s"]
    q_co, q_ro, air_del = _delivered(s.x, s.v, s.abs_pressure("p_cap_pa", c), s.rates["p_cap_pa"],
                                     s.abs_pressure("p_rod_pa", c), s.rates["p_rod_pa"], p_line, c)
    q_m, dp = _motor_flow(p_line - _delivery_drop(q_co, q_ro, c), omega, c)
    residual, lower, higher, air_line, gas = _line_balance(q_co + q_ro - q_m, p_line, dp_line, c)
    q_cyl = cylinder.swept_flow_array(s.v, c.a_cap, c.a_rod)
    terms = {
        "omega*dp": omega * dp, "precharge-*dp/dt": lower * dp_line,
        "precharge+*dp/dt": higher * dp_line, "air*dp/dt": air_del + air_line * dp_line, "gas*dp/dt": gas * dp_line,
        "1": np.ones_like(omega), "dp": dp, "omega": omega, "q_motor": q_m, "dp^2": dp * dp, "dp/dt": dp_line,
        "q_cylinder": q_cyl,
    }
    valid = (np.abs(p_line - c.p_pc) > PRECHARGE_GUARD_PA) & (p_line - c.p_return > NODE_MIN_DRIVE_PA)
    return residual, terms, q_m, valid


_BUILDERS = {"rotor": _rotor, "generator_circuit": _generator, "motor_node": _node}


def _measured_delivery_drop(s: _Signals, c: Constants) -> np.ndarray | float:
    """The hose loss on the chambers' delivery (system._hose_drop_on_delivery, Eq 23 as
    printed: hose_loss_on_delivery = 1) from the measured chamber pressures; 0 in the
    nominal reading, where _motor_flow puts the loss on Q_m. Without both chamber pressures
    the loss stays on Q_m (equal to the delivery in the mean)."""
    if c.hose_delivery == 0.0 or not all(n in s.values for n in ("p_cap_pa", "p_rod_pa")):
        return 0.0
    q_co, q_ro, _ = _delivered(s.x, s.v, s.abs_pressure("p_cap_pa", c), s.rates["p_cap_pa"],
                               s.abs_pressure("p_rod_pa", c), s.rates["p_rod_pa"], s.abs_pressure("p_acc_pa", c), c)
    return _delivery_drop(q_co, q_ro, c)


# The balances over the samples: each sample by the simulator's own laws and balances
# (model/system.py and model/components/), with measured signals in place of the states.

@jit
def _delivery_drop(q_co, q_ro, c):
    out = np.empty(q_co.size)
    for k in range(q_co.size):
        out[k] = _hose_drop_on_delivery(q_co[k], q_ro[k], c)
    return out


@jit
def _motor_flow(p_inlet, omega, c):
    """Motor flow Q_m and pressure drop dp at each sample (Eqs 17-23: system._motor), from
    the pressure at the hose's inlet (the line pressure, less the hose loss on delivery
    where the parameter set reads Eq 23 so)."""
    n = p_inlet.size
    q = np.empty(n)
    dp = np.empty(n)
    for k in range(n):
        out = _motor(p_inlet[k], omega[k], c)
        q[k] = out[0]
        dp[k] = out[3]
    return q, dp


@jit
def _torque_balance(dp, omega, domega, current, c):
    """rotor.torque_balance (Eq 26) at each sample, and the motor torque (Eq 24); the
    resisting torque is evaluate()'s (system.resisting_torque)."""
    n = dp.size
    residual = np.empty(n)
    t_m = np.empty(n)
    for k in range(n):
        t_m[k] = motor.motor_torque(dp[k], c.d_m, c.eta_m)
        residual[k] = rotor.torque_balance(t_m[k], generator.load_torque(current[k], c.k_t),
                                           resisting_torque(omega[k], c)[0], c.j_t, domega[k])
    return residual, t_m


@jit
def _circuit_balance(omega, current, di, c):
    """generator.circuit_balance (Eq 29) at each sample."""
    out = np.empty(omega.size)
    for k in range(omega.size):
        out[k] = generator.circuit_balance(omega[k], current[k], di[k], c.k_v, c.r_in + c.r_load, c.l_in, c.v_d, c.i_d)
    return out


@jit
def _air_sensitivity(p, c):
    """d(1/beta)/d(alpha) at alpha = 0 (Eq 43): the compressibility one unit of air adds,
    -(d beta / d alpha) / beta^2 of the simulator's law (bulk_modulus.air_ratio_slope)."""
    beta_l = bulk_modulus.effective_read(p, c.beta_ref, c.p_ref, 0.0, c.p_atm, c.n_air, c.boes_gauge)[0]
    slope = bulk_modulus.air_ratio_slope(p, c.beta_ref, c.p_ref, 0.0, c.p_atm, c.n_air, c.boes_gauge)
    return -slope / (beta_l * beta_l)


@jit
def _delivered(x, v, p_cap, dp_cap, p_rod, dp_rod, p_line, c):
    """Flow each chamber delivers into the line, and the delivery's sensitivity to the air
    ratio. Which of a chamber's valves passes the flow the signals do not say; where the
    chamber is above the line its inlet valve is shut (leaking, check_valve.shut_flow) and
    the outlet's flow is what the chamber's balance (Eqs 10-11, chamber.volume_balance)
    leaves, whether that valve is open or not; below the line the outlet valve is shut and
    passes its leak. So the split needs no cracking pressure, which a rig's valves may not
    share with the model's."""
    n = x.size
    q_co = np.empty(n)
    q_ro = np.empty(n)
    air = np.empty(n)
    for k in range(n):
        v_cap, v_rod = cylinder.chamber_volumes(x[k], c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)
        q_cap_piston, q_rod_piston = cylinder.displaced_flows(v[k], c.a_cap, c.a_rod)
        air[k] = 0.0
        for i, p_ch, rate, vol, displaced in ((0, p_cap[k], dp_cap[k], v_cap, q_cap_piston),
                                             (1, p_rod[k], dp_rod[k], v_rod, q_rod_piston)):
            if p_ch > p_line[k]:
                beta = _beta(p_ch, c)[0]
                q = chamber.volume_balance(displaced + check_valve.shut_flow(c.p_return - p_ch, c.g_leak), vol, beta,
                                           rate)
                air[k] += vol * _air_sensitivity(p_ch, c) * rate
            else:
                q = check_valve.shut_flow(p_ch - p_line[k], c.g_leak)
            if i == 0:
                q_co[k] = q
            else:
                q_ro[k] = q
    return q_co, q_ro, air


@jit
def _line_balance(q_net, p_line, dp_line, c):
    """The motor node's balance (Eq 16, chamber.volume_balance) with the net flow q_net of
    the valves and the motor: the hose's volume V_T (system._node_volume) and the
    accumulator behind its port, which takes C_acc(P) dP/dt (Eqs 12-14); the change of the
    accumulator's compliance per unit of pre-charge, for a pre-charge a quarter lower and a
    quarter higher (gauge); the air sensitivity of the liquid volumes (Eq 43); and the
    change of the compliance per unit share of the shell the gas loses, -C_gas (Eqs 12-13:
    the gas compliance is linear in the gas volume V_c (1 - share), taken at the nominal's)."""
    n = p_line.size
    residual = np.empty(n)
    lower = np.empty(n)
    higher = np.empty(n)
    air = np.empty(n)
    gas = np.empty(n)
    h = PRECHARGE_STEP * (c.p_pc - c.p_atm)
    for k in range(n):
        p = p_line[k]
        beta, dbeta = _beta(p, c)
        nominal = accumulator.compliance(p, beta, dbeta, c.v_c, c.v_dead, c.p_pc, c.k_gas, c.band, c.band_below)[0]
        residual[k] = chamber.volume_balance(q_net[k] - nominal * dp_line[k], _node_volume(p, c)[0], beta, dp_line[k])
        down = accumulator.compliance(p, beta, dbeta, c.v_c, c.v_dead, c.p_pc - h, c.k_gas, c.band, c.band_below)[0]
        up = accumulator.compliance(p, beta, dbeta, c.v_c, c.v_dead, c.p_pc + h, c.k_gas, c.band, c.band_below)[0]
        lower[k] = (nominal - down) / h
        higher[k] = (up - nominal) / h
        air[k] = (c.v_line + c.v_dead) * _air_sensitivity(p, c)
        gas[k] = -(nominal - c.v_dead / beta)
    return residual, lower, higher, air, gas
