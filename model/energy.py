"""The energy audit: the model's own correctness check (docs/model.md).

Over a window of whole cycles,

    W_in = W_reg + sum(losses) + dE_stored

where W_in = int F v dt is the actuator's work, W_reg = int I^2 R_L dt the energy into the
load, each loss the integral of its dissipation (valves, accumulator port, hose, motor
leakage, motor mechanical, back pressure, return reservoir exchange, friction, copper,
rectifier, the k_T/k_V conversion mismatch), and dE_stored the change in stored energy:
shaft kinetic 1/2 J w^2, inductor 1/2 L I^2, the accumulator's potential int p C(p) dp and
the compression energy of the hose and the chambers.

Powers are integrated by the trapezoidal rule on the output samples; stored energies are
taken from the integrated states (the chambers' by summing p V/beta(p) dP along the
trajectory, since their volume moves), so the balance closes only if the integrator's
states agree with the flows it was given: a check of the numerics, not an identity.
"""

from __future__ import annotations

import math

import numpy as np

from model.added_mechanisms import loss_channels
from model.compiled import jit
from model.components import accumulator, bulk_modulus
from model.system import Constants

LOSS_CHANNELS = (
    "loss_valves_w", "loss_acc_port_w", "loss_hose_w", "loss_leakage_w", "loss_motor_mech_w",
    "loss_back_pressure_w", "power_return_w", "loss_friction_w", "loss_copper_w",
    "loss_rectifier_w", "loss_conversion_w", *loss_channels(),
)


@jit
def integral(y, t):
    """The trapezoidal rule: np.trapezoid(y, t), in one pass without temporaries.

    The intervals are summed into four partial sums, interval k into sum k mod 4, added
    at the end: four independent chains of additions the processor overlaps, where one
    chain waits out every addition's latency (about 4x faster; the same sum to within
    the order of its floating-point additions).
    """
    s0 = s1 = s2 = s3 = 0.0
    n = t.size
    k = 1
    while k + 3 < n:
        s0 += (y[k] + y[k - 1]) * (t[k] - t[k - 1])
        s1 += (y[k + 1] + y[k]) * (t[k + 1] - t[k])
        s2 += (y[k + 2] + y[k + 1]) * (t[k + 2] - t[k + 1])
        s3 += (y[k + 3] + y[k + 2]) * (t[k + 3] - t[k + 2])
        k += 4
    while k < n:
        s0 += (y[k] + y[k - 1]) * (t[k] - t[k - 1])
        k += 1
    return 0.5 * ((s0 + s1) + (s2 + s3))


def _integral(y: np.ndarray, t: np.ndarray) -> float:
    return float(integral(y, t))


@jit
def _integrals(series, t):
    out = np.empty(len(series))
    for j in range(len(series)):
        out[j] = integral(series[j], t)
    return out


def integrals(series: dict[str, np.ndarray], t: np.ndarray) -> dict[str, float]:
    """integral(y, t) of each named series, in one compiled call (not one per series)."""
    arrays = tuple(np.ascontiguousarray(y, dtype=float) for y in series.values())  # one array type: a uniform tuple
    return dict(zip(series, (float(w) for w in _integrals(arrays, t))))


def _beta(p: np.ndarray, c: Constants) -> np.ndarray:
    """The effective bulk modulus (Pa) at each absolute pressure of p (Eqs 43-44)."""
    return bulk_modulus.effective_array(p, c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air, c.boes_gauge)


def _potential(p0: float, p1: float, compliance, c: Constants, n: int = 2001) -> float:
    """int_{p0}^{p1} (p - p_atm) C(p) dp by Simpson-like fine trapezoid in log-pressure."""
    if p0 == p1:
        return 0.0
    grid = np.exp(np.linspace(math.log(p0), math.log(p1), n))
    return _integral((grid - c.p_atm) * compliance(grid), grid)


@jit
def _acc_compliance(p, c):
    """The accumulator's liquid-side compliance C(P) (m3/Pa) at each pressure of p (Eqs 12-15)."""
    out = np.empty(p.size)
    for k in range(p.size):
        beta, dbeta = bulk_modulus.effective_read(p[k], c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air, c.boes_gauge)
        out[k] = accumulator.compliance(p[k], beta, dbeta, c.v_c, c.v_dead, c.p_pc, c.k_gas, c.band,
                                        c.band_below)[0]
    return out


def _chamber_energy(p_gauge: np.ndarray, volume: np.ndarray, c: Constants) -> float:
    """sum of p V/beta dP along the trajectory, by the trapezoidal rule in ln P (where
    the integrand is smooth even as a refilling chamber's pressure falls by decades)."""
    p = p_gauge + c.p_atm
    return _integral(p_gauge * volume * p / _beta(p, c), np.log(p))


def stored_energy_change(ch: dict[str, np.ndarray], c: Constants, j_t: float, l_in: float,
                         chambers_j: float | None = None) -> dict[str, float]:
    """Change of each stored energy (J) between the first and last sample of ch; the
    chambers' summed over ch's samples unless given (model/window_sums.py takes it
    with the channels), the others from the two end samples."""
    w, i = ch["speed_rad_s"], ch["current_a"]
    out = {
        "kinetic_j": 0.5 * j_t * (w[-1] ** 2 - w[0] ** 2),
        "magnetic_j": 0.5 * l_in * (i[-1] ** 2 - i[0] ** 2),
    }
    p_gas = ch["p_gas_pa"][[0, -1]] + c.p_atm
    out["accumulator_j"] = _potential(p_gas[0], p_gas[-1], lambda p: _acc_compliance(p, c), c)
    p_line = ch["p_acc_pa"][[0, -1]] + c.p_atm
    out["hose_j"] = _potential(p_line[0], p_line[-1], lambda p: c.v_line / _beta(p, c), c)
    if chambers_j is None:
        chambers_j = (_chamber_energy(ch["p_cap_pa"], ch["v_cap_m3"], c)
                      + _chamber_energy(ch["p_rod_pa"], ch["v_rod_m3"], c))
    out["chambers_j"] = chambers_j
    return out


AUDITED = ("power_in_w", "power_reg_w", *LOSS_CHANNELS)
"""The channels the audit integrates."""


def audit(time_s: np.ndarray, ch: dict[str, np.ndarray], c: Constants, j_t: float, l_in: float) -> dict:
    """The energy balance over the samples given (use whole cycles). Energies in J."""
    works = integrals({name: ch[name] for name in AUDITED}, time_s)
    return balance(works, stored_energy_change(ch, c, j_t, l_in))


def balance(works: dict[str, float], stored: dict[str, float]) -> dict:
    """The energy balance from the integrals of the AUDITED channels (works, J; others
    ignored) and the change of each stored energy."""
    w_in = works["power_in_w"]
    w_reg = works["power_reg_w"]
    losses = {name.removesuffix("_w") + "_j": works[name] for name in LOSS_CHANNELS}
    residual = w_in - w_reg - sum(losses.values()) - sum(stored.values())
    return {
        "input_j": w_in,
        "regenerated_j": w_reg,
        "losses": losses,
        "stored": stored,
        "residual_j": residual,
        "energy_balance_error": residual / w_in if w_in else math.nan,
    }
