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
