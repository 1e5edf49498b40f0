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
"""

import math

import numpy as np

from model.compiled import jit

_LN10 = math.log(10.0)


@jit
def boes(p: float, beta_ref: float, p_ref: float) -> tuple[float, float]:
    """Boes' bulk modulus (Pa) at absolute pressure p and d(beta)/dp. Eq 44."""
    u = 99.0 * p / p_ref
    beta = 0.5 * beta_ref * math.log1p(u) / _LN10
    return beta, 0.5 * beta_ref * (99.0 / p_ref) / ((1.0 + u) * _LN10)


@jit
def with_entrained_air(
    beta_l: float, dbeta_l: float, p: float, alpha: float, p_atm: float, n: float
) -> tuple[float, float]:
    """Eq 43 applied to a liquid modulus beta_l(p); returns beta and d(beta)/dp."""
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
def air_ratio_slope(p: float, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float) -> float:
    """d(beta)/d(alpha) (Pa) of Eq 43 on Boes' beta_l (Eq 44) at absolute pressure p: the
    air ratio's parameter sensitivity (model/sensitivity.py), also at alpha = 0."""
    beta_l = boes(p, beta_ref, p_ref)[0]
    ratio = (p_atm / p) ** (1.0 / n)
    g = p_atm ** (1.0 / n) / (n * p ** ((n + 1.0) / n))
    num = 1.0 + alpha * ratio
    den = 1.0 + alpha * g * beta_l
    return beta_l * (ratio * den - num * g * beta_l) / (den * den)


@jit
def effective(p: float, beta_ref: float, p_ref: float, alpha: float, p_atm: float, n: float) -> tuple[float, float]:
    """The model's effective bulk modulus: Boes (Eq 44) with entrained air (Eq 43)."""
    beta_l, dbeta_l = boes(p, beta_ref, p_ref)
    return with_entrained_air(beta_l, dbeta_l, p, alpha, p_atm, n)


def effective_array(p: np.ndarray, beta_ref: float, p_ref: float, alpha: float, p_atm: float,
                    n: float, out: np.ndarray | None = None) -> np.ndarray:
    """effective()'s beta (Pa) at every absolute pressure of the array p, into out (a new
    array if None), by numpy's vectorised log1p and power (several times faster than a
    compiled loop's call per sample; the same to a few units in the last place), in
    place in out, without temporaries (whose fresh pages would cost more): Eqs 43-44 for
    the derived channel and the energy audit's sums over a window."""
    beta = np.multiply(99.0, p, out=out)
    np.divide(beta, p_ref, out=beta)
    np.log1p(beta, out=beta)
    np.multiply(0.5 * beta_ref, beta, out=beta)
    np.divide(beta, _LN10, out=beta)
    if alpha == 0.0:
        return beta
    ratio = (p_atm / p) ** (1.0 / n)
    g = alpha * p_atm ** (1.0 / n) / (n * p ** ((n + 1.0) / n))
    den = 1.0 + g * beta
    beta *= 1.0 + alpha * ratio
    beta /= den
    return beta
