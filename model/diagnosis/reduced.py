"""A fit's residuals as the trust region sees them: n + 1 numbers instead of 500k.

scipy's trust-region reflective solver (``least_squares``, method "trf", its exact
trust-region solver) uses the residuals f (m rows, about 500k in a diagnosis) and their
Jacobian J (m x n) only through ||f||, J^T f, the singular values and right vectors of J,
U^T f, and ||J s|| for a step s. Each of them is the same when f and J are written in an
orthonormal basis Q of the columns of [f J]: with the QR factorisation [f J] = Q R
(Householder; R is (n+1) x (n+1)), f = Q R[:, 0] and J = Q R[:, 1:]. With f the first
column, R[:, 0] = (||f||, 0, ..., 0) (the sign of R's first row chosen so): the reduced
residual is known from ||f|| alone, before the slopes are, so the solver's trial points
(simulated without the slopes after a rejection, fitting._Objective) need no Jacobian, and
at an accepted point the reduced Jacobian is R[:, 1:].

The solver's path is the full problem's in exact arithmetic (tests/test_diagnose_parts.py
checks a bounded nonlinear fit to 1e-9); round-off differs. What it saves is the solver's
work on the 500k rows at every iteration: the SVD of J (0.2-0.4 s each, about 13 % of a
diagnosis), the scaled copy of J, J^T f, U^T f and J s at each trial step; one QR of
[f J] at each accepted point takes their place (LAPACK's dgeqrf in place on the
array the slopes are written into: 0.03 s for 330k x 14 on one core, numpy's qr 0.064 s). The full f and J of the end point
(``full``) give the intervals and the gradient.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import lsq_linear


class Reduced:
    """least_squares' residuals and Jacobian in the basis of [f J] (see the module).

    ``residuals(u)`` is the full residual vector (m,), ``transposed_jacobian(u, out)``
    writes J^T into out (n, m) in place: each parameter's column contiguous, as the
    slopes come."""

    def __init__(self, residuals: Callable[[np.ndarray], np.ndarray],
                 transposed_jacobian: Callable[[np.ndarray, np.ndarray], None], size: int):
        self._residuals, self._transposed_jacobian, self.size = residuals, transposed_jacobian, size
        self._u: np.ndarray | None = None
        self._f = np.zeros(0)

    def residuals(self, u: np.ndarray) -> np.ndarray:
        """(||f||, 0, ..., 0): f in the basis whose first vector is f itself."""
        out = np.zeros(self.size + 1)
        out[0] = float(np.linalg.norm(self._full_residuals(u)))
        return out

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """R[:, 1:] of [f J] = Q R, (n+1) x n."""
        f = self._full_residuals(u)
        both = np.empty((self.size + 1, f.size))  # [f J] transposed: column-major for LAPACK
        both[0] = f
        self._transposed_jacobian(u, both[1:])
        factored, _, _, info = lapack.dgeqrf(both.T, overwrite_a=True)  # in place: both.T is Fortran-ordered
        if info != 0:
            raise np.linalg.LinAlgError(f"QR of the residuals and slopes failed (LAPACK dgeqrf info {info})")
        r = np.triu(factored[:self.size + 1])
        if r[0, 0] < 0.0:
            r[0] = -r[0]  # the basis's first vector +f / ||f||, as residuals() has it
        return r[:, 1:]

    def full(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The full residuals (m,) and Jacobian (m, n; a column-major view) at u."""
        f = self._full_residuals(u)
        transposed = np.empty((self.size, f.size))
        self._transposed_jacobian(u, transposed)
        return f, transposed.T

    def _full_residuals(self, u: np.ndarray) -> np.ndarray:
        """f at u; the last point's is kept (the solver asks for the Jacobian right after
        the residuals of the point it accepts)."""
        if self._u is None or not np.array_equal(self._u, u):
            self._u, self._f = np.array(u, dtype=float), self._residuals(u)
        return self._f


def linear_floor(f: np.ndarray, jac: np.ndarray, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """min ||f + J d||^2 over lower <= u + d <= upper: the cost the residuals' Gauss-Newton
    model at u reaches inside the bounds, the floor of the valley a start lies in as far as
    its slopes there tell. The same for the full and the reduced f and J."""
    step = lsq_linear(jac, -f, bounds=(lower - u, upper - u), method="bvls")
    return float(2.0 * step.cost)
