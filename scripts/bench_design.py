#!/usr/bin/env python3
"""
Benchmark of seed 000's Theorem 3 design at Example 3's size (not a test).

Example 3 (notes Sec. 7): n = 6, q = 3, three modes, K = 2 vertices, tau_bar = 1.2,
mu_bar = 0.6, gamma = 5.5, c4 = 0.8, E = G_a = 0.5 I, rate bounds of the notes' table,
failure distributions (0.65 or 0.7, 0.8, 0.9, 0.3). Its graphs are unknown (Fig. 5): a
ring, a star from agent 1 and a chain, each with a spanning tree. The deltas are
decision variables (with the paper's fixed 0.1 the LMIs are infeasible in our reading).
Prints LMI sizes and times for N = 2, 4, 6, 8: the exact channel-group reduction
(default) and, for small N, the full problem. Usage: ``python scripts/bench_design.py
[--full-up-to N]``.
"""

import argparse
import time

from ft_formation.design import delayed_consensus_hinf as s0
import numpy as np


def laplacian(edges, N):
    """Return the Laplacian of the digraph with edges ``(i, j)``: agent i uses j."""
    L = np.zeros((N, N))
    for i, j in edges:
        L[i, j] -= 1.0
        L[i, i] += 1.0
    return L


def example3(N):
    """Return Example 3's Theorem 3 problem with N agents."""
    A = np.kron(np.eye(3), [[0.0, 1.0], [0.0, 0.0]])
    B = np.kron(np.eye(3), [[0.0], [1.0]])
    H = np.kron(np.eye(3), [[1.0, 0.0]])
    graphs = [laplacian([(i, (i - 1) % N) for i in range(N)], N),
              laplacian([(i, 0) for i in range(1, N)], N),
              laplacian([(i, i - 1) for i in range(1, N)], N)]
    low = np.array([[0, 0.2, 0.1], [0.5, 0, 0.5], [1.0, 1.2, 0]])
    high = np.array([[0, 0.8, 0.6], [1.1, 0, 1.32], [1.9, 2.1, 0]])
    specs = [{'type': 'failure_distribution', 'agent': i + 1, 'channel': j + 1,
              'rho_min': 0.65 if i < N // 2 else 0.7, 'rho_tilde': 0.8, 'rho_max': 0.9,
              'serious_prob': 0.3} for i in range(N) for j in range(3)]
    return s0.DelayedConsensusProblem(A=A, B=B, C=np.eye(6), H=H, E=0.5 * np.eye(6),
                                      G_a=0.5 * np.eye(6), laplacians=graphs, rates_low=low,
                                      rates_high=high, tau_bar=1.2, mu_bar=0.6, gamma=5.5, c4=0.8,
                                      deltas=(None, None, None),
                                      fault=s0.remark5_fault(specs, N, 3))


def run(p, label, **kw):
    """Design once and print one line."""
    t0 = time.perf_counter()
    res = s0.design(p, 3, **kw)
    wall = time.perf_counter() - t0
    sz = res.sizes
    print(f'{label:<26} N={p.n_agents}: {sz["n_psi"]} LMIs of {sz["max_dim"]:4d}, '
          f'{sz["n_scalar_vars"]:4d} vars, {res.report.solver} {res.report.status}, '
          f'solve {res.report.time_s:6.2f} s, wall {wall:6.2f} s, '
          f'feasible={res.feasible}, margin {res.worst_margin:.2e}', flush=True)
    return res


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--full-up-to', type=int, default=2,
                        help='also solve the unreduced problem for N up to this')
    args = parser.parse_args()
    clarabel = ('CLARABEL',)            # default settings (chordal decomposition on)
    for N in (2, 4, 6, 8):
        p = example3(N)
        if N <= 6:
            run(p, 'reduced, SCS first')
        res = run(p, 'reduced, Clarabel default', solvers=clarabel)
        if N == 6 and res.feasible:
            for a in range(3):
                print(f'  mode {a + 1}: K1 row 1 = {np.round(res.K1s[a][0, :2], 4)}, '
                      f'K2 row 1 = {np.round(res.K2s[a][0, :2], 4)}')
        if N <= args.full_up_to:
            run(p, 'full, Clarabel default', reduce_channels=False, solvers=clarabel)
    print('decoupled variant: not applicable to Theorem 3 / several modes (Theorem 1, '
          'one mode, F = rho I only); Example 1 in test/test_lmi_seed000.py')
    ring = laplacian([(i, (i - 1) % 8) for i in range(8)], 8)
    p1 = s0.DelayedConsensusProblem(A=np.kron(np.eye(2), [[0.0, 1.0], [0.0, 0.0]]),
                                    B=np.kron(np.eye(2), [[0.0], [1.0]]), C=np.eye(4),
                                    H=np.kron(np.eye(2), [[1.0, 0.0]]), laplacians=[ring],
                                    tau_bar=0.4, mu_bar=0.2, gamma=12.5, c4=0.84, deltas=(0.8,))
    for dec in (False, True):
        t0 = time.perf_counter()
        res = s0.design(p1, 1, decouple=dec, reduce_channels=False)
        print(f'Theorem 1, ring N=8, decouple={dec}: {res.sizes["n_psi"]} LMIs of '
              f'{res.sizes["max_dim"]}, {time.perf_counter() - t0:.2f} s, '
              f'feasible={res.feasible}')


if __name__ == '__main__':
    main()
