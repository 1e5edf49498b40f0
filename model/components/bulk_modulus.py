"""Effective bulk modulus of the oil (Section 4.2, Eqs 43-47).

Boes' model (Eq 44), used by the paper, with its application parameters 0.5, 99 and 1:

    beta_l = 0.5 beta_ref log10(99 P / P_ref + 1)

P is absolute: the paper's range 9,860-12,450 bar (Eqs 45-47) is met for 43-119 bar.
Boes' form goes to zero as P -> 0, which keeps a refilling chamber's pressure positive
(it behaves like released gas); with states in log-pressure this is exactly what keeps the
refilling chamber physical (model/components/chamber.py).

Entrained air (Eq 43, Backe and Murrenhoff) with air ratio alpha at atmospheric pressure
P_a and polytropic index n, applied to the liquid's modulus beta_l (the paper writes it with
a constant beta_ref; applying it to Boes' beta_l keeps alpha = 0 the paper's model):

    beta = beta_l (1 + alpha (P_a/P)^(1/n)) / (1 + alpha P_a^(1/n) beta_l / (n P^((n+1)/n)))

Structural variant (a rig's oil, not the model's; daq/sim/variants.py): Boes' law read on
gauge pressure. Eq 44 does not say which pressure its P is, and a builder who takes the
gauge reading of his transducers gets a softer oil at low pressure (a fifth softer at 1
bar gauge, 0.6 % at 40 bar). Gauge pressure is negative below atmospheric, where Boes'
log would fall below zero, so the reading is regularised to stay the absolute one at
vacuum: with the share ``gauge`` of it,

    P_B = P - gauge P_a P / (P + P_a)

(gauge = 1: P - P_a + P_a^2/(P + P_a), the gauge pressure to 2.5 % of an atmosphere above
40 bar, half the absolute one at 1 atm, 0 at vacuum). gauge = 0 is the model's law,
computed as before. The entrained air's Eq 43 stays on the absolute P (a gas law).
"""

import math

import numpy as np

from model.compiled import jit

_LN10 = math.log(10.0)


@jit
def boes(p: float, beta_ref: float, p_ref: float) -> tuple[float, float]:
    """Boes' bulk modulus (Pa) at absolute pressure p (Pa) and d(beta)/dp, for the
    reference modulus beta_ref (Pa) at reference pressure p_ref (Pa). Eq 44."""
    u = 99.0 * p / p_ref
    beta = 0.5 * beta_ref * math.log1p(u) / _LN10
    return beta, 0.5 * beta_ref * (99.0 / p_ref) / ((1.0 + u) * _LN10)


@jit
def boes_pressure(p: float, p_atm: float, gauge: float) -> tuple[float, float]:
    """The pressure P_B (Pa) Boes' law is read on at absolute pressure p (Pa), and dP_B/dp:
    p itself, less the share ``gauge`` (1) of the regularised atmosphere p_atm (Pa; module
    docstring)."""
    q = p_atm / (p + p_atm)
    return p - gauge * p * q, 1.0 - gauge * q * q


@jit
def boes_read(p: float, beta_ref: float, p_ref: float, p_atm: float, gauge: float) -> tuple[float, float]:
    """Boes' bulk modulus (Pa, Eq 44) read on P_B (``boes_pressure``) and d(beta)/dp."""
    if gauge == 0.0:
        return boes(p, beta_ref, p_ref)
    p_b, dp_b = boes_pressure(p, p_atm, gauge)
    beta, dbeta = boes(p_b, beta_ref, p_ref)
    return beta, dbeta * dp_b


@jit
def with_entrained_air(
    beta_l: float, dbeta_l: float, p: float, alpha: float, p_atm: float, n: float
) -> tuple[float, float]:
    """Eq 43 applied to a liquid modulus beta_l(p) (Pa, slope dbeta_l in Pa/Pa) at absolute
    pressure p (Pa), air ratio alpha (1) at atmospheric p_atm (Pa), polytropic index n (1):
    beta (Pa) and d(beta)/dp."""
    if alpha == 0.0:
        return beta_l, dbeta_l
    ratio = (p_atm / p) ** (1.0 / n)
    num = 1.0 + alpha * ratio
    dnum = -alpha * ratio / (n * p)
    g = alpha * p_atm ** (1.0 / n) / (n * p ** ((n + 1.0) / n))
    dg = -(n + 1.0) / n * g / p
    den = 1.0 + g * beta_l
    dden = dg * beta_l + g * dbeta_l
    beta = beta_l * num / den
    return beta, beta * (dbeta_l / beta_l + dnum / num - dden / den)


@jit
def air_ratio_slope(p: float, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float,
                    gauge: float) -> float:
    """d(beta)/d(alpha) (Pa) of Eq 43 on Boes' beta_l (Eq 44, read as ``boes_read``) at
    absolute pressure p: the air ratio's parameter sensitivity (model/sensitivity.py),
    also at alpha = 0."""
    beta_l = boes_read(p, beta_ref, p_ref, p_atm, gauge)[0]
    ratio = (p_atm / p) ** (1.0 / n)
    g = p_atm ** (1.0 / n) / (n * p ** ((n + 1.0) / n))
    num = 1.0 + alpha * ratio
    den = 1.0 + alpha * g * beta_l
    return beta_l * (ratio * den - num * g * beta_l) / (den * den)


@jit
def effective_read(p: float, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float,
                   gauge: float) -> tuple[float, float]:
    """The effective bulk modulus beta (Pa) and d(beta)/dp (Pa/Pa) at absolute pressure p
    (Pa): Boes' law (Eq 44, reference modulus beta_ref in Pa at reference pressure p_ref in
    Pa) read on P_B (``boes_read``: the share ``gauge``, 1, on gauge pressure, with the
    atmosphere p_atm in Pa), with entrained air (Eq 43: air ratio alpha, 1, polytropic
    index n, 1). The rig's modulus; gauge = 0 is the model's, ``effective``."""
    beta_l, dbeta_l = boes_read(p, beta_ref, p_ref, p_atm, gauge)
    return with_entrained_air(beta_l, dbeta_l, p, alpha, p_atm, n)


@jit
def effective(p: float, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float) -> tuple[float, float]:
    """The model's effective bulk modulus (Pa) and its slope: ``effective_read`` with Boes'
    law on absolute pressure (Eqs 43-44)."""
    return effective_read(p, beta_ref, p_ref, alpha, p_atm, n, 0.0)


@jit
def effective_array(p: np.ndarray, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float,
                    gauge: float = 0.0, out: np.ndarray | None = None) -> np.ndarray:
    """``effective_read``'s beta (Pa) at every absolute pressure (Pa) of the array p, into
    out (a new array if None): the law's array form, a compiled loop over it (Eqs 43-44)."""
    beta = np.empty_like(p) if out is None else out
    for k in range(p.size):
        beta[k] = effective_read(p[k], beta_ref, p_ref, alpha, p_atm, n, gauge)[0]
    return beta
