"""The one compilation setting for the model's numerics.

numba, cached on disk (the first run of a fresh checkout compiles for ~15 s, later runs
load the cache). error_model="numpy" lets divisions follow IEEE (inf/nan) instead of
raising, which removes a branch from every division in the right-hand side.
"""

import numba

jit = numba.njit(cache=True, error_model="numpy")

jit_inline = numba.njit(cache=True, error_model="numpy", inline="always")
"""The same, inlined by numba into each compiled caller (its body becomes part of
theirs): for the per-sample channel code, which a real call per sample would hand the
run's ~50 constants every time."""

jit_sums = numba.njit(cache=True, error_model="numpy", fastmath={"reassoc"})
"""The same, free to reassociate floating-point additions and nothing else (no
assumption that values are finite): for the sums over many samples, which the compiler
then vectorises, several partial sums added at the end (model/window_sums.py). A sum
changes by the order of its additions' round-off."""
