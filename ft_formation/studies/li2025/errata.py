"""
The errata of seed 002, computed: each printed form beside the restored one (report rows).

* the printed ``C = [I; 0]`` (``k > m``) makes the allocation the identity and ``R_u``
  collapse to ``[R_v]_11`` (notes_002 Sec. 3.4);
* Theorem 1's weight as printed fails Lemma 1; the corrected one meets it (Sec. 3.3);
* the Laplacian of Sec. 5.2 printed without its minus signs (81 non-negative numbers):
  its rows do not sum to 0, so the followers' equilibrium is not agreement with the
  leader;
* ``W = (1 + eps) I - P`` printed as a sum: the allocation then gives a failing actuator
  MORE of the effort;
* the gain integral grows without bound with its horizon (nilpotent ``A``);
* the printed failure entries outside [0, 1], refused by the ``failure`` fault as they
  are, with the reason, and clipped in our reading;
* the kinematics' lost signs (``ydd = -g phi``) change nothing in the chain form, whose
  attitude state is the acceleration over ``g``.

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Eqs. (7), (18),
(29), Theorem 1, Lemmas 1-2, Sec. 5.2 (the graph), Secs. 6.5-6.6 (the fault tables);
notes_002 Secs. 1.1, 3.3-3.4, 4.5, 5.2, 6.5-6.6.

"""

from __future__ import annotations

import re

from ft_formation.core.allocators.fault_weighted_qp import weighted_pseudo_inverse
from ft_formation.core.controllers.lqr_consensus import (
    equivalent_input_weight, open_loop_integral, printed_input_weight)
from ft_formation.core.expr import TimeFunction
from ft_formation.core.faults import fault_from_spec, FaultSpecError
from ft_formation.studies.li2025.scenarios_source import (
    chain_model, FAULTS, FOLLOWER_EDGES, ONSET, PINNED)
import numpy as np

__all__ = ['errata_rows', 'followers_laplacian', 'printed_entries']

_CLIP = re.compile(r'^clip\((.*), 0, 1\)$')


def followers_laplacian() -> tuple[np.ndarray, np.ndarray]:
    """Return the restored ``L`` of Sec. 5.2 (followers, agent ids 2-10) and ``L_l``."""
    L = np.zeros((9, 9))
    for i, j in FOLLOWER_EDGES:
        a, b = i - 2, j - 2
        L[a, b] = L[b, a] = -1.0
        L[a, a] += 1.0
        L[b, b] += 1.0
    pin = np.zeros((9, 9))
    for p in PINNED:
        pin[p - 2, p - 2] = 1.0
    return L, pin


def printed_entries() -> list[tuple[int, int, int, str]]:
    """Return ``(scenario, agent, channel, printed expression)`` of every clipped entry."""
    out = []
    for case, table in FAULTS.items():
        for agent, row in table.items():
            for ch, value in enumerate(row, start=1):
                match = _CLIP.match(value) if isinstance(value, str) else None
                if match:
                    out.append((case, agent, ch, match.group(1)))
    return out


def _allocation_rows() -> list[str]:
    C = np.vstack([np.eye(3), np.zeros((3, 3))])
    w = np.array([1.001, 0.501, 0.001])
    W = np.diag(w)
    alloc = W @ C.T @ np.linalg.pinv(C @ W @ C.T) @ C
    R_u = equivalent_input_weight(C, w, 40.0 * np.eye(6), pinv=True)
    C2 = np.hstack([np.eye(3), np.eye(3)])
    w2 = np.r_[w, np.full(3, 1.001)]
    R_v = 40.0 * np.eye(3)
    good = np.linalg.inv(equivalent_input_weight(C2, w2, R_v))
    bad = np.linalg.inv(printed_input_weight(C2, w2, R_v))
    lemma = np.linalg.inv(R_v)
    rho = np.r_[0.0, 0.5, 1.0, 0.0, 0.0, 0.0]
    w_sum = 1.001 + rho                        # (1 + eps) I + P, the sign lost
    return [
        f'| printed C = [I; 0], rho = (0, 0.5, 1): max abs of W C^T (C W C^T)^+ C - I | '
        f'{np.abs(alloc - np.eye(3)).max():.2e} (the allocation is the identity) |',
        f'| same: R_u = W^-1 + C^T (R_v - (C W C^T)^+) C | diag {np.diag(R_u).round(6)} = '
        '[R_v]_11, whatever the fault |',
        f'| C = [I I]: max abs of C R_u^-1 C^T - R_v^-1, corrected R_u | '
        f'{np.abs(C2 @ good @ C2.T - lemma).max():.2e} |',
        f'| C = [I I]: max abs of C R_u^-1 C^T - R_v^-1, R_u as printed | '
        f'{np.abs(C2 @ bad @ C2.T - lemma).max():.2e} (Lemma 1 fails) |',
        f'| C = [I I], rho_2 = 0.5: share of actuator 2 in W C^T (C W C^T)^-1 | '
        f'{weighted_pseudo_inverse(C2, w2)[1, 1]:.4f} (0.5 when healthy) |',
        f'| C = [I I], rho_3 = 1 (outage): share of actuator 3 | '
        f'{weighted_pseudo_inverse(C2, w2)[2, 2]:.2e} |',
        f'| W printed as (1 + eps) I + P: share of actuator 2 (rho 0.5) / 3 (outage) | '
        f'{weighted_pseudo_inverse(C2, w_sum)[1, 1]:.4f} / '
        f'{weighted_pseudo_inverse(C2, w_sum)[2, 2]:.4f} (more to the failing ones) |',
    ]


def _graph_rows() -> list[str]:
    L, pin = followers_laplacian()
    printed = np.abs(L)
    ones = np.ones(9)
    restored = np.linalg.solve(L + pin, pin @ ones)          # the followers' equilibrium
    signless = np.linalg.solve(printed + pin, pin @ ones)
    return [
        f'| Laplacian of Sec. 5.2 restored: row sums; eigenvalues of L + L_l | '
        f'{np.abs(L @ ones).max():g}; {np.round(np.linalg.eigvalsh(L + pin), 4)} |',
        f'| same, as printed (no minus signs): row sums | {(printed @ ones).astype(int)} |',
        '| followers at rest, in units of the leader (x = (L + L_l)^-1 L_l 1 x_0): '
        f'restored / printed | {np.round(restored, 3).min():g}-{np.round(restored, 3).max():g}'
        f' / {np.round(signless, 3).min():g}-{np.round(signless, 3).max():g} (printed: no '
        'agreement) |',
    ]


def _gain_rows() -> list[str]:
    A, _ = chain_model(4, 3)
    norms = [np.linalg.norm(2.0 * open_loop_integral(A, 50.0 * np.eye(12), T))
             for T in (1.0, 5.0, 10.0, 20.0)]
    return ['| the gain integral, UAV (Q = 50 I): norm of int_0^T, T = 1, 5, 10, 20 s | '
            + ', '.join(f'{n:.3g}' for n in norms) + ' (no limit: A is nilpotent; the '
            "Riccati gain instead, and the paper's cut at each horizon below) |"]


def _fault_rows(t_end: float = 20.0) -> list[str]:
    rows = []
    t = np.linspace(ONSET, t_end, 1501)
    for case, agent, ch, text in printed_entries():
        spec = {'agent': agent, 'channel': ch, 'type': 'failure', 'value': text,
                'start': ONSET}
        try:
            fault_from_spec(spec, 3)
            verdict = 'accepted'
        except FaultSpecError as err:
            verdict = 'refused: ' + str(err).split(': ', 1)[-1]
        rho = TimeFunction(text)
        values = np.array([rho(tt) for tt in t])
        rows.append(f'| scenario {case}, agent {agent} rho_{ch} = {text} as printed: range on '
                    f'[{ONSET:g}, {t_end:g}] s | {values.min():.3g} to {values.max():.3g}; '
                    f'{verdict}; clipped into [0, 1] in our reading |')
    return rows


def errata_rows() -> list[str]:
    """Return the errata table, every row computed."""
    return (['| check | value |', '|---|---|'] + _allocation_rows() + _graph_rows()
            + _gain_rows() + _fault_rows()
            + ['| kinematics, Eq. (7): ydd = -g phi printed as y = g phi | no effect in the '
               'chain form: its attitude state is the acceleration over g (a sign of the '
               'angle, not of the dynamics) |'])
