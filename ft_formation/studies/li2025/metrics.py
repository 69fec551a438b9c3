"""
The written-rule numbers of one li2025 run (the rules are in ``report.py``'s docstring).

Errors against the leader on the components each follower has, the signed peaks and
fluctuation counts after the fault, settling, IAE, control effort, each scheme's realised
cost, the allocator's slack and status, and the fault-induced deviation from the same
scheme's fault-free run.

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Eqs. (21)-(22)
(the costs), Sec. 4, Figs. 4-19.

"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

__all__ = ['deviation', 'errors', 'fault_free', 'metrics_of', 'ONSET', 'realised_cost',
           'SETTLE_THRESHOLD']

#: Fault onset of every li2025 scenario (s) and the settling band (m).
ONSET = 5.0
SETTLE_THRESHOLD = 1.0


def errors(scenario, trace) -> dict:
    """Return ``{component: (N, K) error}`` against the leader, NaN where not measured."""
    space = list(scenario.space.components)
    err = np.array(trace.error, dtype=float)            # (N, K, m), leader NaN
    out = {}
    for name in ('x', 'y', 'z', 'vx', 'vy', 'vz'):
        e = err[:, :, space.index(name)].copy()
        for a in range(scenario.n_agents):
            kind = scenario.agent_type(a)
            if name not in kind.components:
                e[a] = np.nan
            elif kind.model.state_bounds and name in ('z', 'vz'):
                e[a] = np.nan                          # the UUV surface: a gap, not 0
        out[name] = e
    return out


def _signed_peak(e: np.ndarray, mask: np.ndarray) -> float:
    window = e[:, mask]
    if not np.isfinite(window).any():
        return float('nan')
    k = np.nanargmax(np.abs(window))
    return float(window.flat[k])


def metrics_of(scenario, trace) -> dict:
    """Return the written-rule numbers of one run."""
    t = np.asarray(trace.t)
    after = t >= ONSET
    errs = errors(scenario, trace)
    out = {'peak': {}, 'count': {}}
    for name, e in errs.items():
        out['peak'][name] = _signed_peak(e, after)
        team = np.nanmax(np.abs(e[:, after]), axis=0)
        if team.size and np.isfinite(team).any():
            peaks, _ = find_peaks(team, prominence=0.1 * np.nanmax(team))
            out['count'][name] = int(len(peaks))
        else:
            out['count'][name] = 0
    pos = np.sqrt(np.nansum(np.stack([errs[c] ** 2 for c in ('x', 'y', 'z')]), axis=0))
    team_pos = np.nanmax(pos, axis=0)
    above = np.flatnonzero(team_pos >= SETTLE_THRESHOLD)
    out['settling'] = (None if above.size and above[-1] == len(t) - 1
                       else float(t[above[-1] + 1]) if above.size else 0.0)
    out['final_pos'] = float(team_pos[-1])
    out['iae'] = float(np.nansum(pos) * trace.dt)
    u = np.nan_to_num(np.asarray(trace.u_cmd, dtype=float))
    out['effort'] = float(np.sum(u[1:] ** 2) * trace.dt)
    out['cost'] = realised_cost(scenario, trace)
    slack = trace.extra.get('alloc.slack')
    stage = trace.extra.get('alloc.stage')
    out['slack_max'] = float(np.nanmax(slack)) if slack is not None else None
    out['slack_share'] = (float(np.nanmean(stage[np.isfinite(stage)]))
                          if stage is not None and np.isfinite(stage).any() else None)
    status = trace.extra.get('alloc.status')
    out['not_solved'] = (int(np.sum(np.isfinite(status) & (status != 1.0)))
                         if status is not None else None)
    return out


def realised_cost(scenario, trace) -> float:
    """
    Return ``sum_i int (e_i^T Q_i e_i + v_i^T R_i v_i) dt`` over the followers (Eqs. (21)-(22)).

    Each scheme's own objective as run: ``Q_i``, ``R_i`` of the agent's type, ``e_i`` its
    error against the leader on its own components (the UUV's ``z``/``vz`` gap counted
    as 0, as in :func:`errors`), ``v_i = C u_i`` with the type's ``input_map`` (the
    allocated schemes' virtual input) or ``u_i`` itself (the traditional scheme, whose
    ``R`` is then Sec. 4's ``R_u``). Rectangle rule at the control period.
    """
    space = list(scenario.space.components)
    errs = np.asarray(trace.error, dtype=float)
    u_all = np.asarray(trace.u_cmd, dtype=float)
    total = 0.0
    for a in range(scenario.n_agents):
        if a == scenario.space.leader:
            continue
        kind = scenario.agent_type(a)
        sec = scenario.raw['agents']['types'][kind.name]['controller']
        cols = [space.index(c) for c in kind.components]
        e = np.nan_to_num(errs[a][:, cols])
        if kind.model.state_bounds:
            e[:, [kind.components.index(c) for c in ('z', 'vz')]] = 0.0
        n = e.shape[1]
        u = np.nan_to_num(u_all[a][:, :kind.model.q])
        v = u @ np.asarray(sec['input_map'], float).T if 'input_map' in sec else u
        Q, R = (np.asarray(sec[w], float) if isinstance(sec[w], list)
                else float(sec[w]) * np.eye(size) for w, size in (('Q', n), ('R', v.shape[1])))
        total += float(np.sum(np.einsum('ki,ij,kj->k', e, Q, e)
                              + np.einsum('ki,ij,kj->k', v, R, v)) * trace.dt)
    return total


def deviation(scenario, trace, reference) -> dict:
    """Return ``{component: max |x - x^0|}`` after the onset (the fault-induced part)."""
    t = np.asarray(trace.t)
    after = t >= ONSET
    space = list(scenario.space.components)
    fx, rx = np.asarray(trace.formation_x), np.asarray(reference.formation_x)
    out = {}
    for name in ('x', 'y', 'z', 'vx', 'vy', 'vz'):
        d = np.abs(fx[1:, :, space.index(name)] - rx[1:, :, space.index(name)])[:, after]
        out[name] = float(np.nanmax(d)) if np.isfinite(d).any() else float('nan')
    return out


def fault_free(scenario):
    """Return ``scenario`` without its faults (the reference of :func:`deviation`)."""
    import dataclasses
    return dataclasses.replace(scenario, faults=[], name=scenario.name + '_fault_free')
