"""Rig backends by name, in python-can's manner (`can.interfaces.BACKENDS`): a module and a
class each, imported only when chosen. `regen run --backend` offers the keys.

Both backends give a `daq.hal.Rig` (the same `CanRig` host path): `can` on the campaign's
bus to the real rig's nodes, `sim` on python-can's virtual bus to the simulated nodes.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, ClassVar, Protocol

import can

from campaign.planning.runs import ManualStep
from campaign.planning.spec import Campaign
from daq.hal import Rig

if TYPE_CHECKING:
    from campaign.execution.sim_options import SimOptions

BACKENDS: dict[str, tuple[str, str]] = {
    "sim": ("campaign.execution.backends.sim", "SimulatedBackend"),
    "can": ("campaign.execution.backends.can", "CanBackend"),
}
"""Backend name -> (module, class)."""

ManualStepHook = Callable[[ManualStep], None]
"""The hands at the rig: what the backend does itself once the operator has confirmed a
manual step (nothing at the real rig, where the operator did it)."""


class RigBackend(Protocol):
    simulated: ClassVar[bool]
    """Whether software may stand in for the operator at manual steps (`--yes`)."""

    @staticmethod
    def connect(campaign: Campaign, sim_options: SimOptions | None,
                listeners: Sequence[can.Listener]) -> AbstractContextManager[tuple[Rig, ManualStepHook]]:
        """The campaign's rig, connected; `listeners` get every frame on its bus."""
        ...


class UnknownBackend(ValueError):
    """A backend name not in BACKENDS."""


def load_backend(name: str) -> type[RigBackend]:
    """The backend class registered under `name`, imported now."""
    try:
        module, cls = BACKENDS[name]
    except KeyError:
        raise UnknownBackend(f"rig backend {name!r} not supported; choose one of {', '.join(BACKENDS)}") from None
    return getattr(importlib.import_module(module), cls)
