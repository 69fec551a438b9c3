"""
Read the topology: the ``graphs`` section (the modes) and the ``switching`` law.

Each mode of ``graphs.modes`` is a :class:`~ft_formation.core.graph.Graph` given by
edges, a Laplacian or an adjacency matrix, and must contain a directed spanning tree
(seed 000, Assumption A1). ``switching`` chooses the law ``sigma(t)`` over those modes
(``core/switching.py``) and the initial mode; without it the first mode holds forever.
"""

from __future__ import annotations

from typing import Any, Mapping

from ft_formation.core import fields, switching
from ft_formation.core.errors import ConfigError
from ft_formation.core.graph import Graph
import numpy as np

__all__ = ['read_graphs', 'read_switching']

#: The keys each switching law takes besides ``law`` and ``initial_mode``.
_SWITCHING_KEYS = {
    'sojourn_rates': ('rates_low', 'rates_high', 'h_ref', 'interpolation'),
    'semi_markov': ('jump', 'sojourn'),
    'markov': ('generator',),
    'fixed': ('schedule',),
}
#: Sojourn law name -> (class, its parameters in constructor order).
_SOJOURN_LAWS = {
    'exponential': (switching.Exponential, ('rate',)),
    'weibull': (switching.Weibull, ('shape', 'scale')),
    'uniform': (switching.Uniform, ('low', 'high')),
    'deterministic': (switching.Deterministic, ('value',)),
}


def read_graphs(data: Any, key: str, n_agents: int) -> list[Graph]:
    """
    Read ``graphs``: one graph per entry of ``modes``, in mode order.

    Raises
    ------
    ConfigError
        Not exactly one of ``edges``, ``laplacian``, ``adjacency`` in a mode, a bad
        matrix or edge, or a mode without a directed spanning tree.

    """
    sec = fields.mapping(data, key, ('modes',), ('modes',))
    mkey = fields.join_key(key, 'modes')
    modes = fields.sequence(sec['modes'], mkey)
    if not modes:
        raise ConfigError(mkey, 'at least one mode is required')
    graphs = []
    for m, entry in enumerate(modes):
        ekey = fields.join_key(mkey, m)
        spec = fields.mapping(entry, ekey, ('name', 'edges', 'laplacian', 'adjacency'))
        given = [k for k in ('edges', 'laplacian', 'adjacency') if k in spec]
        if len(given) != 1:
            raise ConfigError(ekey, 'give exactly one of edges, laplacian, adjacency; got '
                              f'{", ".join(given) or "none"}')
        kind = given[0]
        gkey = fields.join_key(ekey, kind)
        name = fields.string(spec.get('name', f'mode{m + 1}'), fields.join_key(ekey, 'name'))
        try:
            if kind == 'edges':
                graph = Graph.from_edges(n_agents, _edges(spec['edges'], gkey, n_agents), name)
            else:
                mat = fields.matrix(spec[kind], gkey, rows=n_agents, cols=n_agents,
                                    symbol=f'(N={n_agents} agents)')
                graph = (Graph.from_laplacian(mat, name) if kind == 'laplacian'
                         else Graph(mat, name))
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(gkey, str(exc)) from None
        if not graph.has_spanning_tree():
            raise ConfigError(ekey, f'mode {m + 1} ({name}) has no directed spanning tree '
                              '(seed 000, Assumption A1)')
        graphs.append(graph)
    return graphs


def _edges(value: Any, key: str, n_agents: int) -> list[tuple[int, int, float]]:
    """Read 1-based ``[receiver, sender(, weight)]`` edges as 0-based weighted triples."""
    items = fields.sequence(value, key)
    out = []
    seen = set()
    for k, edge in enumerate(items):
        ekey = fields.join_key(key, k)
        if not isinstance(edge, (list, tuple)) or len(edge) not in (2, 3):
            raise ConfigError(ekey, 'expected [receiver, sender] or [receiver, sender, '
                              f'weight] (agents 1..{n_agents}), got {edge!r}')
        i = fields.integer(edge[0], ekey + '[1]', lo=1, hi=n_agents)
        j = fields.integer(edge[1], ekey + '[2]', lo=1, hi=n_agents)
        w = (fields.real(edge[2], ekey + '[3]', lo=0.0, lo_open=True) if len(edge) == 3
             else 1.0)
        if i == j:
            raise ConfigError(ekey, f'self-loop at agent {i}')
        if (i, j) in seen:
            raise ConfigError(ekey, f'duplicate edge {i} <- {j}')
        seen.add((i, j))
        out.append((i - 1, j - 1, w))
    return out


def read_switching(data: Any, key: str, s: int) -> tuple[Any, int]:
    """
    Read ``switching`` for ``s`` modes: the law object and the 0-based initial mode.

    Absent, the law is ``fixed`` on mode 1. A ``fixed`` schedule's first mode is the
    initial mode; an ``initial_mode`` given beside it must agree.
    """
    if data is None:
        data = {'law': 'fixed'}
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {fields.type_name(data)}')
    if 'law' not in data:
        raise ConfigError(fields.join_key(key, 'law'), 'missing required key')
    kind = fields.string(data['law'], fields.join_key(key, 'law'), tuple(_SWITCHING_KEYS))
    sec = fields.mapping(data, key, ('law', 'initial_mode') + _SWITCHING_KEYS[kind])
    ikey = fields.join_key(key, 'initial_mode')
    initial = fields.integer(sec.get('initial_mode', 1), ikey, lo=1, hi=s) - 1

    def square(name: str) -> np.ndarray:
        if name not in sec:
            raise ConfigError(fields.join_key(key, name),
                              f'missing required key for law {kind!r}')
        return fields.matrix(sec[name], fields.join_key(key, name), rows=s, cols=s,
                             symbol=f'(s={s} modes, one row and column per graph mode)')

    try:
        if kind == 'sojourn_rates':
            low, high = square('rates_low'), square('rates_high')
            h_ref = fields.real(sec.get('h_ref', 1.0), fields.join_key(key, 'h_ref'),
                                lo=0.0, lo_open=True)
            interp = fields.string(sec.get('interpolation', 'ramp'),
                                   fields.join_key(key, 'interpolation'),
                                   switching.SojournRates.INTERPOLATIONS)
            vkey = key
            law_obj = switching.SojournRates(low, high, h_ref, interp)
        elif kind == 'semi_markov':
            jump = square('jump')
            vkey = fields.join_key(key, 'jump')
            laws = _sojourn_laws(sec.get('sojourn'), fields.join_key(key, 'sojourn'), s)
            law_obj = switching.SemiMarkov(jump, laws)
        elif kind == 'markov':
            vkey = fields.join_key(key, 'generator')
            law_obj = switching.Markov(square('generator'))
        else:
            skey = fields.join_key(key, 'schedule')
            sched = sec.get('schedule', [[0.0, initial + 1]])
            rows = fields.sequence(sched, skey)
            if not rows:
                raise ConfigError(skey, 'at least one [time, mode] entry is required')
            times, modes = [], []
            for k, row in enumerate(rows):
                rkey = fields.join_key(skey, k)
                if not isinstance(row, (list, tuple)) or len(row) != 2:
                    raise ConfigError(rkey, f'expected [time, mode], got {row!r}')
                times.append(fields.real(row[0], rkey + '[1]', lo=0.0))
                modes.append(fields.integer(row[1], rkey + '[2]', lo=1, hi=s) - 1)
            if times[0] != 0.0:
                raise ConfigError(fields.join_key(skey, 0), 'the schedule must start at time 0.0')
            if any(b <= a for a, b in zip(times, times[1:])):
                raise ConfigError(skey, 'times must be strictly increasing')
            if 'initial_mode' in sec and modes[0] != initial:
                raise ConfigError(ikey, f'initial_mode {initial + 1} differs from the '
                                  f"schedule's first mode {modes[0] + 1}")
            initial = modes[0]
            vkey = skey
            law_obj = switching.FixedSchedule(times, modes, n_modes=s)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(vkey, str(exc)) from None
    return law_obj, initial


def _sojourn_laws(value: Any, key: str, s: int) -> list:
    """Read ``switching.sojourn`` of a semi-Markov law: one sojourn law per mode."""
    if value is None:
        raise ConfigError(key, "missing required key for law 'semi_markov'")
    items = fields.sequence(value, key, s, 'sojourn laws (one per mode)')
    laws = []
    for a, item in enumerate(items):
        lkey = fields.join_key(key, a)
        if not isinstance(item, Mapping) or 'law' not in item:
            raise ConfigError(lkey, 'expected {law: exponential|weibull|uniform|'
                              'deterministic, ...}')
        name = fields.string(item['law'], fields.join_key(lkey, 'law'), tuple(_SOJOURN_LAWS))
        cls, params = _SOJOURN_LAWS[name]
        spec = fields.mapping(item, lkey, ('law',) + params, ('law',) + params)
        args = [fields.real(spec[p], fields.join_key(lkey, p)) for p in params]
        try:
            laws.append(cls(*args))
        except ValueError as exc:
            raise ConfigError(lkey, str(exc)) from None
    return laws
