"""The mechanisms added one to a file (model/added_mechanism.py): each module here named
after its mechanism's id, holding one ``MECHANISM``. Found by listing this package, so
adding a mechanism is adding a file (then `regen channels`, which regenerates the compiled
model's part of it, model/added_kernel.py, and the channel kernel).

The modules are imported when first asked for (``added_mechanisms()``), not with this
package: each compiles its law with numba, which the light users of the parameter set need
not load.
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache

from model.added_mechanism import KERNEL_PATH, AddedMechanism, kernel_source


@cache
def found() -> dict[str, AddedMechanism]:
    """module name -> its MECHANISM, for every module of this package, by name."""
    out: dict[str, AddedMechanism] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        mechanism = getattr(importlib.import_module(f"{__name__}.{info.name}"), "MECHANISM", None)
        if not isinstance(mechanism, AddedMechanism) or mechanism.id != info.name:
            raise ValueError(f"model/added_mechanisms/{info.name}.py must define MECHANISM = "
                             f"AddedMechanism(id={info.name!r}, ...) (model/added_mechanism.py)")
        out[info.name] = mechanism
    return out


def added_mechanisms() -> tuple[AddedMechanism, ...]:
    """Every added mechanism, in the order of its module's name."""
    return tuple(found().values())


def loss_channels() -> tuple[str, ...]:
    """Their power channels, which the energy audit counts as losses."""
    return tuple(m.loss_channel for m in added_mechanisms())


def kernel() -> str:
    """The source model/added_kernel.py should have."""
    return kernel_source(added_mechanisms())


def write_kernel() -> str:
    """Rewrite model/added_kernel.py from the files found; its path."""
    KERNEL_PATH.write_text(kernel())
    return str(KERNEL_PATH)
