"""
An extra controller that lives outside the package: proof that a method is one module.

``damped_consensus`` (registered below, imported through ``FT_FORMATION_PLUGINS``): one
gain ``K`` for tracking and consensus, the neighbour term scaled by a constant
``coupling`` that the agent records in its telemetry (so a test can tell from a bag that
this law, and no built-in one, ran)::

    u_i = psi_i - K (x_hat_i - h_i - r) - coupling K sum_j a_ij (xi_i(s) - xi_j(s)) - f_hat_i

with ``psi_i`` the feed-forward of the delayed-consensus tracker (Yu et al., Drones 2024,
Eq. (14)) and ``K`` the LQR gain of the nominal model for ``Q = I``, ``R = I``.

References
----------
Yu et al., Drones 2024: Eq. (7) with ``K_1 = K``, ``K_2 = coupling K``; Eq. (14).

"""

from ft_formation.core import fields
from ft_formation.core.controllers.base import Controller, ControllerConfig
from ft_formation.core.controllers.delayed_consensus_tracker import (check_formation,
                                                                     FormationController)
from ft_formation.core.gains import lqr_gain
from ft_formation.core.registry import Method, register
import numpy as np


def read(section, key, ctx):
    """Validate ``{type, coupling}`` (coupling > 0, default 0.75)."""
    sec = fields.mapping(section, key, ('type', 'coupling'))
    coupling = fields.real(sec.get('coupling', 0.75), fields.join_key(key, 'coupling'),
                           lo=0.0, lo_open=True)
    check_formation(ctx)
    gain = lqr_gain(ctx.model.A, ctx.model.B, np.eye(ctx.model.n), np.eye(ctx.model.q))
    return ControllerConfig(kind='damped_consensus', gains_source='scenario',
                            check={'coupling': coupling, 'K': gain.tolist()})


class DampedConsensus(Controller):
    """One agent of the law above."""

    def __init__(self, config, ctx):
        """Build the law from the checked settings."""
        gain = np.array(config.check['K'])
        self.coupling = float(config.check['coupling'])
        self.law = FormationController(ctx.model.A, ctx.model.B, [gain],
                                       [self.coupling * gain], compensate=ctx.compensate)
        self.payload_size = ctx.model.n
        self.offset, self.reference = ctx.offset, ctx.reference

    def payload(self, inp):
        """Return ``xi_i = x_hat_i - h_i``."""
        return inp.x_hat - inp.h

    def command(self, inp, consensus):
        """Return the command; everything passes the actuators."""
        psi = self.law.psi(inp.h, self.offset.derivative(inp.t), inp.r,
                           self.reference.derivative(inp.t))
        return self.law.command(0, inp.x_hat - inp.h - inp.r, consensus, psi, inp.f_hat), None


register(Method(kind='controller', name='damped_consensus',
                summary='test plugin: one LQR gain for tracking and damped consensus',
                read=read, build=DampedConsensus), replace=True)
