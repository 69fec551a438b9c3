"""
The closed loop of the whole heterogeneous team, linear and fault-free, and its spectrum.

``lqr_consensus``'s gain check is the homogeneous-team one (one agent type against the
eigenvalues of its degree-scaled Laplacian), so it cannot see what the coupling BETWEEN
types does. Here the followers' errors against the leader, ``xi_i = x_i - x_0`` on agent
``i``'s own components, obey (continuous time, no faults, no delay, one topology mode)::

    xi_i' = A_i xi_i + B_v,i v_i,    v_i = -c_i K_i e_i,
    e_i   = sum_j a_ij (xi_i - xi_j)      on the entries both agents have,
          + sum_j a_ij xi_i               on the entries of ``unshared_zero`` that j lacks,

with the leader's ``xi_0 = 0`` (it moves with ``u = 0``, so its trajectory solves every
follower's model on the follower's components, attitude 0). That is exactly the law of
``core/controllers/lqr_consensus.py`` as the agents pair their payloads by name: the
matrix is built from the scenario's own types, gains, degrees and graph. Its slowest
eigenvalue is the rate at which the team reaches the leader (``test/test_li2025.py``
runs the matrix exponential against the engine's fault-free run). A run samples this
loop (commands held over a period, ``e_i`` one period old): :func:`sampled_radius` is
that loop's spectral radius, which a large gain can push above 1 while the continuous
loop stays stable.

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Eqs. (19)-(20)
(consensus errors), (27)-(29) (the law), Sec. 5.2 (the graph).

"""

from __future__ import annotations

from ft_formation.core.plant import zoh_discretise
import numpy as np

__all__ = ['follower_matrix', 'follower_parts', 'sampled_radius', 'slowest_poles']


def follower_parts(scenario, mode: int = 0) -> tuple[np.ndarray, np.ndarray, list]:
    """
    Return ``(A, F, blocks)``: ``xi' = A xi + B_v v`` with the law ``B_v v = -F xi``.

    ``blocks`` lists ``(agent index, components, offset)`` in the order of ``xi``.
    """
    leader = scenario.space.leader
    graph = scenario.graphs[mode]
    blocks, offset = [], 0
    for a in range(scenario.n_agents):
        if a == leader:
            continue
        comps = tuple(scenario.agent_type(a).components)
        blocks.append((a, comps, offset))
        offset += len(comps)
    where = {a: (comps, off) for a, comps, off in blocks}
    A, F = np.zeros((offset, offset)), np.zeros((offset, offset))
    for a, comps, off in blocks:
        kind = scenario.agent_type(a)
        config = kind.controller
        n = len(comps)
        rows = slice(off, off + n)
        A[rows, rows] = np.asarray(kind.model.A, dtype=float)
        G = np.zeros((n, offset))           # e_a = G @ xi
        for j, w in graph.in_neighbours(a):
            if j == leader:
                G[:, rows] += w * np.eye(n)
                continue
            theirs, joff = where[j]
            for r, name in enumerate(comps):
                if name in theirs:
                    G[r, off + r] += w
                    G[r, joff + theirs.index(name)] -= w
                elif name in config.unshared_zero:
                    G[r, off + r] += w
        c = float(np.asarray(config.degrees)[mode, a])
        gain = np.asarray(config.B_v, dtype=float) @ np.asarray(config.K, dtype=float)
        F[rows, :] = c * gain @ G
    return A, F, blocks


def follower_matrix(scenario, mode: int = 0) -> tuple[np.ndarray, list]:
    """
    Return ``(M, blocks)``: ``xi' = M xi`` over the followers, and their state blocks.

    ``blocks`` lists ``(agent index, components, offset)`` in the order of ``xi``.
    """
    A, F, blocks = follower_parts(scenario, mode)
    return A - F, blocks


def sampled_radius(scenario, mode: int = 0) -> float:
    """
    Return the spectral radius of the team's loop as a run samples it (below 1: stable).

    A run holds each command over the period ``dt`` (zero-order hold), and an agent forms
    ``e_i`` from its neighbours' samples of the previous period, each paired with its own
    payload AT THAT SAMPLE'S STAMP (``core/agent.py``; a sample stamped ``t`` is usable
    from ``t + dt`` on, ``core/engine.py``). So the whole of ``e_i`` is one period old,
    and with ``z_k = [xi_k; xi_(k-1)]``::

        z_(k+1) = [[Phi, -Gamma], [I, 0]] z_k,   Phi = e^(A dt), Gamma = int_0^dt e^(A s) ds F

    (``plant.zoh_discretise``). A gain whose continuous loop is stable can fail here: the
    paper's gain integral at long horizons (``integral_gain.py``).
    """
    A, F, _ = follower_parts(scenario, mode)
    phi, (gamma,) = zoh_discretise(A, [F], scenario.dt)
    n = A.shape[0]
    step = np.block([[phi, -gamma], [np.eye(n), np.zeros((n, n))]])
    return float(np.abs(np.linalg.eigvals(step)).max())


def slowest_poles(scenario, count: int = 3, mode: int = 0) -> list[complex]:
    """Return the ``count`` eigenvalues of largest real part (one of each conjugate pair)."""
    M, _ = follower_matrix(scenario, mode)
    eigs = np.linalg.eigvals(M)
    eigs = eigs[eigs.imag >= -1e-12]
    order = np.argsort(-eigs.real, kind='stable')
    out: list[complex] = []
    for e in eigs[order]:
        if all(abs(e - o) > 1e-6 for o in out):
            out.append(complex(e))
        if len(out) == count:
            break
    return out
