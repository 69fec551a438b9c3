"""
Direct allocation (allocator ``direct``, the default): every virtual input is one actuator.

``u = v``: the vehicle's input matrix ``B`` already maps actuator commands to the state,
as in every model whose actuators are not redundant. The section takes no parameters
besides ``type``.

References
----------
Yu et al., Drones 2024 and Liu et al., IEEE TCNS 2018 apply the controller's command to
the actuators directly (``u^F = F u``, resp. ``B u``): no allocation step.

"""

from __future__ import annotations

from typing import Any

from ft_formation.core import fields
from ft_formation.core.registry import Method, register
import numpy as np

__all__ = ['DirectAllocation', 'METHOD']


class DirectAllocation:
    """
    ``u = v`` for a vehicle with ``q`` actuator channels.

    Parameters
    ----------
    q : int
        Number of channels.

    """

    def __init__(self, q: int):
        """Set up; parameters are on the class."""
        self.size = int(q)

    def allocate(self, v: np.ndarray, t: float) -> np.ndarray:
        """Return ``v`` itself (no copy: the identity must not change a number)."""
        return v


def read(section: Any, key: str, model) -> dict:
    """Validate ``allocator`` (only ``type``); return the settings (``q`` of the model)."""
    fields.mapping(section, key, ('type',))
    return {'q': model.q}


def build(settings: dict, ctx: Any = None) -> DirectAllocation:
    """Return one agent's allocator."""
    return DirectAllocation(settings['q'])


METHOD = register(Method(
    kind='allocator', name='direct', summary='one virtual input per actuator, u = v',
    read=read, build=build))
