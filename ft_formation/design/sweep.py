"""
Design sweeps: the smallest attenuation level over a grid of delay bounds.

How much H-infinity performance a larger delay costs is the curve ``gamma_min(tau_bar)``
of seed 000's theorems: at each delay bound of the grid, :func:`min_gamma` of
:mod:`ft_formation.design.delayed_consensus_hinf` (one SDP in ``gamma^2``, with its
bisection fallback) and the numpy re-check of the design there. The points are
independent, so they are spread over a mapper: this machine's process pool
(:class:`ft_formation.core.montecarlo.PoolMapper`) or a Dask cluster
(:class:`ft_formation.cluster.DaskMapper`); each point is the same function of the same
problem on any of them, so the curve does not depend on where it ran (only the solve
times do).

``ft-formation design SCENARIO --sweep-tau A:B:N [--cluster ADDRESS] [--workers W]``
prints the table and writes it as JSON.

References
----------
.. [1] Yu et al., Drones 2024, 8(12), 778 ("seed 000"): Theorems 1-3 (the LMIs at fixed
   ``tau_bar``; ``gamma`` enters only ``Theta44 = -gamma^2 c4^2 I``).

"""

from __future__ import annotations

import math
import re
import warnings

from ft_formation.core.errors import ConfigError

__all__ = ['parse_grid', 'sweep_point', 'sweep', 'MAX_POINTS']

#: Most grid points one command accepts (each is a full SDP).
MAX_POINTS = 200
_RANGE = re.compile(r'^\s*([^:]+):([^:]+):([^:]+)\s*$')


def _positive(text: str, key: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(key, f'expected a number, got {text.strip()!r}') from None
    if not (value > 0.0 and math.isfinite(value)):
        raise ConfigError(key, f'a delay bound is a finite number > 0, got {text.strip()}')
    return value


def parse_grid(text, key: str = '--sweep-tau') -> list:
    """
    Return the grid written as ``A:B:N`` (N points from A to B) or ``v1,v2,...``.

    Raises
    ------
    ConfigError
        One line naming ``key``: not a number, not > 0, ``B <= A``, ``N`` not in
        2..:data:`MAX_POINTS`, repeated values.

    """
    text = str(text)
    match = _RANGE.match(text)
    if match:
        lo, hi = _positive(match[1], key), _positive(match[2], key)
        count = match[3].strip()
        if not count.isdigit() or not 2 <= int(count) <= MAX_POINTS:
            raise ConfigError(key, f'N of A:B:N is an integer in 2..{MAX_POINTS}, got {count!r}')
        if hi <= lo:
            raise ConfigError(key, f'B of A:B:N must exceed A, got {lo:g}:{hi:g}')
        n = int(count)
        return [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    values = [_positive(item, key) for item in text.split(',')]
    if len(values) > MAX_POINTS:
        raise ConfigError(key, f'at most {MAX_POINTS} points, got {len(values)}')
    if len(set(values)) != len(values):
        raise ConfigError(key, 'a value is repeated')
    return values


def sweep_point(tau_bar: float, problem, theorem: int) -> dict:
    """
    Return the smallest ``gamma`` of ``theorem`` at ``tau_bar`` and how it was found.

    Returns
    -------
    dict
        ``tau_bar``, ``min_gamma`` (None if no ``gamma`` passes), ``feasible``,
        ``margin`` (the smallest numpy re-check margin at the minimum), ``solver``,
        ``status``, ``time_s`` and ``reason`` (one line when infeasible).

    """
    from ft_formation.design import delayed_consensus_hinf as dc
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')       # the row has the solver's status
        gamma, res = dc.min_gamma(problem.with_(tau_bar=float(tau_bar)), theorem)
    feasible = gamma is not None and res.feasible
    return {'tau_bar': float(tau_bar), 'min_gamma': float(gamma) if feasible else None,
            'feasible': bool(feasible),
            'margin': float(res.worst_margin) if res.checks else None,
            'solver': res.report.solver, 'status': res.report.status,
            'time_s': round(float(res.report.time_s), 3),
            'reason': '' if feasible else (res.reason or 'infeasible')}


def sweep(problem, theorem: int, taus, mapper=None, progress=None) -> list:
    """
    Return one :func:`sweep_point` row per delay bound of ``taus``, in order.

    Parameters
    ----------
    problem : DelayedConsensusProblem
        The design problem (its own ``tau_bar`` is replaced at each point).
    theorem : int
        1, 2 or 3.
    taus : sequence of float
        The grid.
    mapper : optional
        Where the points run (``workers`` and ``in_order(fn, items, shared)``); default this
        machine's process pool.
    progress : callable, optional
        Called with each row as it arrives (in order).

    """
    from ft_formation.core.montecarlo import PoolMapper
    mapper = mapper or PoolMapper()
    rows = []
    for row in mapper.in_order(sweep_point, list(taus), (problem, theorem)):
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows
