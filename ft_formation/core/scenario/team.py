"""
Read the team: the ``agents`` and ``formation`` sections of a scenario.

``agents`` gives the count, the vehicle model, the initial states and the optional
per-agent disturbance ``w_i(t)``; ``formation`` the per-agent variables, the offsets
``h_i(t)`` and the reference ``r(t)``.

The vehicle model is read by the vehicle method its ``type`` names (``core/registry.py``);
this module checks only what every method shares: shapes and finiteness on the check grid.
Whether the formation suits a control law is the controller's check.
"""

from __future__ import annotations

import numbers
from typing import Any, Mapping

from ft_formation.core import fields
from ft_formation.core.errors import ConfigError
from ft_formation.core.expr import compile_expr, ExprError, VectorFunction
from ft_formation.core.registry import DEFAULTS, lookup
from ft_formation.core.vehicles import VehicleLoadContext
import numpy as np

__all__ = ['DEFAULT_FEASIBILITY_TOL', 'read_agents', 'read_disturbance', 'read_formation']

#: Default allowed residual of seed 000, Eq. (15).
DEFAULT_FEASIBILITY_TOL = 1e-6
#: Names a formation variable may not take: the expression's own variables and constants.
_RESERVED = ('t', 'i', 'N', 'pi', 'e')


def read_agents(data: Any, key: str, run_grid: np.ndarray) -> tuple[int, Any, np.ndarray, Any]:
    """
    Read ``agents``: the count, the vehicle model (through its method), initial states.

    The model's ``type`` names the vehicle method (default ``linear``); what a model must
    satisfy for a controller (e.g. ``B`` of full column rank) is the controller's check.

    Returns
    -------
    tuple
        ``(n_agents, model, x0, disturbance)``: ``x0`` the frozen ``(N, n)`` initial
        states, ``disturbance`` the raw ``agents.disturbance`` entry (None when absent),
        read later once the model's ``nw`` is known.

    """
    sec = fields.mapping(data, key, ('count', 'model', 'initial_states', 'disturbance'),
                         ('count', 'model', 'initial_states'))
    n_agents = fields.integer(sec['count'], fields.join_key(key, 'count'), lo=1)
    mkey = fields.join_key(key, 'model')
    section = sec['model']
    if not isinstance(section, Mapping):
        raise ConfigError(mkey, f'expected a mapping, got {fields.type_name(section)}')
    method = lookup('vehicle', section.get('type', DEFAULTS['vehicle']),
                    fields.join_key(mkey, 'type'))
    model = method.read(section, mkey, VehicleLoadContext(run_grid))
    n = model.n
    x0 = fields.matrix(sec['initial_states'], fields.join_key(key, 'initial_states'),
                       rows=n_agents, cols=n, symbol=f'(N={n_agents} agents x n={n} states)')
    return n_agents, model, fields.frozen(x0), sec.get('disturbance')


def read_disturbance(spec: Any, key: str, n_agents: int, nw: int, grid: np.ndarray
                     ) -> list[VectorFunction] | None:
    """
    Read ``agents.disturbance``: one ``w_i(t)`` of size ``nw`` per agent, None when absent.

    Its expressions may use ``i`` and ``N`` (not the formation variables); each must be
    finite on ``grid``.
    """
    if spec is None:
        return None
    consts = [{'i': float(i + 1), 'N': float(n_agents)} for i in range(n_agents)]
    disturbance = fields.per_agent_vectors(spec, key, n_agents, nw, consts)
    for i, w in enumerate(disturbance):
        fields.check_finite_on(w, grid, key, f'disturbance of agent {i + 1}')
    return disturbance


def _agent_constants(variables: Any, key: str, n_agents: int) -> list[dict[str, float]]:
    """Evaluate ``formation.variables`` for each agent (in order; may use earlier ones)."""
    if variables is None:
        variables = {}
    if not isinstance(variables, Mapping):
        raise ConfigError(key, f'expected a mapping name: expression, got '
                          f'{fields.type_name(variables)}')
    out = []
    for i in range(1, n_agents + 1):
        consts: dict[str, float] = {'i': float(i), 'N': float(n_agents)}
        for name, src in variables.items():
            vkey = fields.join_key(key, str(name))
            if not isinstance(name, str) or not name.isidentifier():
                raise ConfigError(vkey, 'variable names must be identifiers')
            if name in _RESERVED:
                raise ConfigError(vkey, f'{name!r} is reserved ({", ".join(_RESERVED)})')
            if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
                raise ConfigError(vkey, f'expected an expression, got {fields.type_name(src)}')
            try:
                consts[name] = compile_expr(src, (), consts)()
            except ExprError as exc:
                raise ConfigError(vkey, f'for agent {i}: {exc}') from None
        out.append(consts)
    return out


def read_formation(data: Any, key: str, model: Any, n_agents: int, grid: np.ndarray
                   ) -> tuple[list[VectorFunction], VectorFunction, float]:
    """
    Read ``formation``: offsets ``h_i(t)``, reference ``r(t)``, feasibility tolerance.

    Only finiteness is checked here; whether the formation suits the control law (e.g.
    feasibility, or zero offsets for a regulator) is the controller's check.
    """
    sec = fields.mapping(data, key,
                         ('variables', 'offsets', 'reference', 'feasibility_tolerance'),
                         ('offsets', 'reference'))
    consts = _agent_constants(sec.get('variables'), fields.join_key(key, 'variables'),
                              n_agents)
    okey = fields.join_key(key, 'offsets')
    offsets = fields.per_agent_vectors(sec['offsets'], okey, n_agents, model.n, consts)
    rkey = fields.join_key(key, 'reference')
    reference = fields.time_vector(sec['reference'], rkey, model.n, {'N': float(n_agents)})
    tol = fields.real(sec.get('feasibility_tolerance', DEFAULT_FEASIBILITY_TOL),
                      fields.join_key(key, 'feasibility_tolerance'), lo=0.0)
    fields.check_finite_on(reference, grid, rkey, 'reference')
    for i, h in enumerate(offsets):
        fields.check_finite_on(h, grid, okey, f'offset of agent {i + 1}')
    return offsets, reference, tol
