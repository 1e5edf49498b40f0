"""The summary's sums over a window of a run, taken in the channel pass itself.

Solution.summary() reports means and peaks over the run's last whole cycles and closes
the energy audit there (model/solution.py, model/energy.py): trapezoid integrals of 22
channels and of the swept flow, 5 maxima and a minimum, and the chambers' compression
energy. Computed from the stored channels, that re-reads half of the run's 31 MB of
channels after they left the cache. When the window is known before the run (simulate()
knows the experiment's period), derive_block adds each chunk of samples to these sums
right after computing that chunk's channels, while they are in the cache: one pass over
the channels instead of two. The same sums as the per-channel computation to within the
order of their floating-point additions (tests/test_model_channels.py).

Each integral is the trapezoid rule on the run's time axis (energy.integral's), its
terms regrouped by sample: each sample's value times its weight, the time from the
sample before it to the sample after (one side alone at the window's ends), so that a
chunk's sum needs its own samples alone and one product per sample and row (the weights
shared by the rows). The chambers' energy integrates
p V P / beta(P) over ln P (energy._chamber_energy), ln P being the log-pressure state
itself (exact where a refilling chamber's pressure falls far below atmospheric, there
the per-channel ln(p_gauge + p_atm) loses it: NaN once the sum rounds to 0, as on a
class C road at 10 kHz) and beta(P) by the law's array form over the window before the
pass (bulk_modulus.effective_array).

cycle_sums takes a whole cycle's integrals of MEANS and SWEPT and its peaks the same way,
over the cycle's part of a block already computed (a run streamed in parts,
model/streaming.py: Solution.cycles()'s numbers to round-off, in one compiled pass).
"""

from __future__ import annotations

import numpy as np

from model.compiled import jit_sums
from model.components import bulk_modulus, cylinder
from model.derived import DERIVED_NAMES
from model.energy import AUDITED
from model.system import Y_CAP, Y_ROD, Constants

MEANS = ("power_in_w", "power_reg_w", "power_captured_w", "torque_motor_nm", "loss_friction_w", "speed_rad_s",
         "q_motor_geometric_m3_s", "p_motor_pa", "p_acc_pa", "voltage_v", "current_a", "torque_nm")
"""The channels whose means over the window the summary reports."""
INTEGRATED = (*MEANS, *(name for name in AUDITED if name not in MEANS))
"""Every channel the summary or the energy audit integrates over the window."""
MAXIMA = ("p_acc_pa", "p_cap_pa", "speed_rad_s", "current_a", "force_n")
MINIMA = ("force_n",)
SWEPT = "swept"
"""The flow the piston sweeps (m3/s, cylinder.swept_flow), integrated with the channels:
the summary's eta_v divides the motor's by it."""
CHAMBERS = (("p_cap_pa", "v_cap_m3", Y_CAP), ("p_rod_pa", "v_rod_m3", Y_ROD))
"""Each chamber's gauge-pressure and volume channels and its log-pressure state."""

_ROWS = np.array([DERIVED_NAMES.index(name) for name in INTEGRATED])
_MAX_ROWS = np.array([DERIVED_NAMES.index(name) for name in MAXIMA])
_MIN_ROWS = np.array([DERIVED_NAMES.index(name) for name in MINIMA])
_CHAMBER_ROWS = np.array([[DERIVED_NAMES.index(p), DERIVED_NAMES.index(v)] for p, v, _ in CHAMBERS])
_CHAMBER_STATES = np.array([state for _, _, state in CHAMBERS])
_SWEPT_AT = len(INTEGRATED)
_CHAMBERS_AT = _SWEPT_AT + 1
_MAX_AT = _CHAMBERS_AT + len(CHAMBERS)
_MIN_AT = _MAX_AT + len(MAXIMA)
N_VALUES = _MIN_AT + len(MINIMA)
_MEAN_ROWS = np.array([DERIVED_NAMES.index(name) for name in MEANS])
N_CYCLE_VALUES = len(MEANS) + 1 + len(MAXIMA) + len(MINIMA)
"""A cycle's values (cycle_sums): twice the trapezoid sums of MEANS and SWEPT, then the
MAXIMA's maxima and the MINIMA's minima."""


class WindowSums:
    """The summary's sums over the samples start.. of a run at time_s, zero until
    derive_block fills them (Simulator.run_from_present(..., sums=)). The integrals
    are twice the trapezoid rule's sum, halved when read.

    values, if given, are the sums so far of the blocks before, which these add to (a
    run streamed block by block, model/streaming.py: time_s is then one block's, starting
    with the last sample of the block before, so that each of the trapezoid's intervals
    lies in one block and the blocks' sums add up to the run's)."""

    def __init__(self, time_s: np.ndarray, start: int, values: np.ndarray | None = None) -> None:
        self.time_s = np.ascontiguousarray(time_s, dtype=float)
        if not 0 <= start < self.time_s.size:
            raise ValueError(f"the window's start {start} is not a sample of the {self.time_s.size} given")
        self.start = start
        self.values = empty_values() if values is None else values

    def integrals(self) -> dict[str, float]:
        """The trapezoid integral of each INTEGRATED channel and of SWEPT over the window."""
        return {name: 0.5 * float(w) for name, w in zip((*INTEGRATED, SWEPT), self.values[:_CHAMBERS_AT])}

    def maxima(self) -> dict[str, float]:
        return {name: float(m) for name, m in zip(MAXIMA, self.values[_MAX_AT:_MIN_AT])}

    def minima(self) -> dict[str, float]:
        return {name: float(m) for name, m in zip(MINIMA, self.values[_MIN_AT:])}

    def chambers_j(self) -> float:
        """The change of the chambers' compression energy over the window (J)."""
        return 0.5 * float(self.values[_CHAMBERS_AT:_MAX_AT].sum())

    def kernel_arguments(self, log_pressures: np.ndarray, states: np.ndarray, c: Constants) -> tuple:
        """What _derive_block takes for the sums, the pressures in states: the window's
        start, the time axis, the chambers' ln P and beta(P) over the window, the values."""
        if states.shape[1] != self.time_s.size:
            raise ValueError(f"a block of {states.shape[1]} samples, sums over {self.time_s.size}")
        moduli = np.empty_like(log_pressures)
        for row, state in zip(moduli, _CHAMBER_STATES):
            bulk_modulus.effective_array(states[state, self.start:], c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air,
                                         c.boes_gauge, row)
        return np.uint64(self.start), self.time_s, log_pressures, moduli, self.values


def empty_values() -> np.ndarray:
    """WindowSums.values before any sample: zero sums, peaks -inf and +inf."""
    values = np.zeros(N_VALUES)
    values[_MAX_AT:_MIN_AT] = -np.inf
    values[_MIN_AT:] = np.inf
    return values


def chamber_log_pressures(states: np.ndarray, sums: WindowSums | None) -> np.ndarray:
    """The chambers' log-pressure states over the window (a copy: derive_block's exp
    then overwrites them), none without sums."""
    start = states.shape[1] if sums is None else sums.start
    return states[_CHAMBER_STATES, start:]


def kernel_arguments(sums: WindowSums | None, log_pressures: np.ndarray, states: np.ndarray, c: Constants) -> tuple:
    """WindowSums.kernel_arguments, or without sums a window past the block's end."""
    if sums is not None:
        return sums.kernel_arguments(log_pressures, states, c)
    return np.uint64(states.shape[1]), np.zeros(1), log_pressures, log_pressures, np.zeros(N_VALUES)


@jit_sums
def accumulate(out, states, vs, c, k0, k1, start, time_s, log_p, beta, values) -> None:
    """Add the block's samples k0..k1-1 that are in the window (from start on) to values:
    each row's trapezoid sum, the swept flow's and the chambers', and the maxima and
    minima (NaN if a sample is, as numpy's max). A trapezoid sum is taken as each
    sample's value times its weight, the interval it ends plus the one it starts (the
    two sides' sums regrouped by sample: one product per sample and row, the weights
    shared by the rows). Indices unsigned, as in _derive_block, so that the loops
    vectorise (reassociating the sums' additions)."""
    first = max(k0, start)
    if first >= k1:
        return
    weight = _weights(time_s, first, k1, start)
    for j in range(_ROWS.size):
        values[j] += _weighted_sum(out[_ROWS[j]], weight, first, k1)
    values[_SWEPT_AT] += _swept_sum(vs, c, weight, first, k1)
    for j in range(_CHAMBER_ROWS.shape[0]):
        p_row, v_row, state = _CHAMBER_ROWS[j, 0], _CHAMBER_ROWS[j, 1], _CHAMBER_STATES[j]
        weight = _weights(log_p[j], first - start, k1 - start, np.uint64(0))
        s = 0.0
        for k in range(first, k1):
            s += out[p_row, k] * out[v_row, k] * states[state, k] / beta[j, k - start] * weight[k - first]
        values[_CHAMBERS_AT + j] += s
    for j in range(_MAX_ROWS.size):
        values[_MAX_AT + j] = _peak(out[_MAX_ROWS[j]], first, k1, values[_MAX_AT + j], 1.0)
    for j in range(_MIN_ROWS.size):
        values[_MIN_AT + j] = -_peak(out[_MIN_ROWS[j]], first, k1, -values[_MIN_AT + j], -1.0)


def empty_cycle_values() -> np.ndarray:
    """A cycle's values (cycle_sums) before any sample: zero sums, peaks -inf and +inf."""
    values = np.zeros(N_CYCLE_VALUES)
    values[len(MEANS) + 1:N_CYCLE_VALUES - len(MINIMA)] = -np.inf
    values[N_CYCLE_VALUES - len(MINIMA):] = np.inf
    return values


def cycle_integrals(values: np.ndarray) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """A cycle's values as the trapezoid integrals of MEANS and SWEPT, the maxima and the minima."""
    integrals = {name: 0.5 * float(w) for name, w in zip((*MEANS, SWEPT), values)}
    maxima = {name: float(m) for name, m in zip(MAXIMA, values[len(MEANS) + 1:])}
    minima = {name: float(m) for name, m in zip(MINIMA, values[N_CYCLE_VALUES - len(MINIMA):])}
    return integrals, maxima, minima


@jit_sums
def cycle_sums(out, vs, c, time_s, k0, k1, values) -> None:
    """Add the samples k0..k1-1 of a block's channels out (N_CHANNELS, n), at velocities vs
    and times time_s, to a cycle's values (N_CYCLE_VALUES): the trapezoid sums of the
    interval between them (twice, by the regrouped weights of accumulate), the maxima and
    the minima. Solution.cycles' integrals of a cycle's part in a block, in one compiled
    pass over it (not a numpy pass per channel and peak)."""
    n_means = _MEAN_ROWS.size
    weight = _weights(time_s[k0:k1], np.uint64(0), np.uint64(k1 - k0), np.uint64(0))
    for j in range(n_means):
        values[j] += _weighted_sum(out[_MEAN_ROWS[j]], weight, k0, k1)
    values[n_means] += _swept_sum(vs, c, weight, k0, k1)
    for j in range(_MAX_ROWS.size):
        values[n_means + 1 + j] = _peak(out[_MAX_ROWS[j]], np.uint64(k0), np.uint64(k1), values[n_means + 1 + j], 1.0)
    for j in range(_MIN_ROWS.size):
        at = n_means + 1 + _MAX_ROWS.size + j
        values[at] = -_peak(out[_MIN_ROWS[j]], np.uint64(k0), np.uint64(k1), -values[at], -1.0)


@jit_sums
def _weighted_sum(row, weight, first, end):
    """The sum of row[k] weight[k - first] over k = first .. end - 1."""
    s = 0.0
    for k in range(first, end):
        s += row[k] * weight[k - first]
    return s


@jit_sums
def _swept_sum(vs, c, weight, first, end):
    """The swept flow's weighted sum over k = first .. end - 1 (cylinder.swept_flow at each
    velocity)."""
    s = 0.0
    for k in range(first, end):
        s += cylinder.swept_flow(vs[k], c.a_cap, c.a_rod) * weight[k - first]
    return s


@jit_sums
def _weights(axis, first, end, start):
    """The trapezoid rule's weight of each sample first..end-1 of axis (time or ln P)
    over the window start..: axis[k+1] - axis[k-1], one side alone at the window's ends
    (those two samples apart, so that the loop over the others loads contiguous samples
    and vectorises: a clamped index in it would not)."""
    one = np.uint64(1)
    last = np.uint64(axis.size - 1)
    weight = np.empty(end - first)
    for k in range(max(first, start + one), min(end, last)):
        weight[k - first] = axis[k + one] - axis[k - one]
    if first == start:
        weight[0] = axis[min(start + one, last)] - axis[start]
    if end > last:
        weight[last - first] = axis[last] - axis[max(last, start + one) - one]
    return weight


@jit_sums
def _peak(row, first, end, peak, sign):
    """The largest of peak and sign * row[first:end], NaN if any is; four running maxima,
    which the processor overlaps."""
    m0 = m1 = m2 = m3 = peak
    k = first
    while k + np.uint64(3) < end:
        m0 = _larger(m0, sign * row[k])
        m1 = _larger(m1, sign * row[k + np.uint64(1)])
        m2 = _larger(m2, sign * row[k + np.uint64(2)])
        m3 = _larger(m3, sign * row[k + np.uint64(3)])
        k += np.uint64(4)
    while k < end:
        m0 = _larger(m0, sign * row[k])
        k += np.uint64(1)
    return _larger(_larger(m0, m1), _larger(m2, m3))


@jit_sums
def _larger(m, x):
    """max(m, x), NaN if either is (numpy's maximum)."""
    return m if x <= m or m != m else x
