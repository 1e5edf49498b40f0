"""Rig backends by name, in python-can's manner (`can.interfaces.BACKENDS`): a module and a
class each, imported only when chosen. `regen run --backend` offers the keys.

Both backends give a `daq.hal.Rig` (the same `CanRig` host path): `can` on the campaign's
bus to the real rig's nodes, `sim` on python-can's virtual bus to the simulated nodes.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, ClassVar, Protocol

if TYPE_CHECKING:  # annotations only: the registry imports nothing heavy (regen --help)
    from collections.abc import Sequence
    from contextlib import AbstractContextManager

    import can

    from campaign.execution.sim_options import SimOptions
    from campaign.planning.runs import ManualStep
    from campaign.planning.spec import Campaign
    from daq.hal import Rig


BACKENDS: dict[str, tuple[str, str]] = {
    "sim": ("campaign.execution.backends.sim", "SimulatedBackend"),
    "can": ("campaign.execution.backends.can", "CanBackend"),
}
"""Backend name -> (module, class)."""


class Hands(Protocol):
    """What a backend does at the rig itself, beside the host path."""

    rig_record: dict[str, object] | None
    """What the run file says of the rig (the simulated rig's variant and seed), or None."""

    def manual_step(self, step: ManualStep) -> None:
        """Once the operator has confirmed a manual step (nothing at the real rig, where the
        operator did it; the simulated rig fits the accumulator)."""

    def recording(self, run_id: str) -> None:
        """A run's stream is about to start."""


class RigBackend(Protocol):
    simulated: ClassVar[bool]
    """Whether software may stand in for the operator at manual steps (`--yes`)."""

    @staticmethod
    def connect(campaign: Campaign, sim_options: SimOptions | None,
                listeners: Sequence[can.Listener]) -> AbstractContextManager[tuple[Rig, Hands]]:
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
