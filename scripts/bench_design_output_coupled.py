#!/usr/bin/env python3
"""
Benchmark of seed 004's verified design (design/output_coupled_ftc_verified.py; not a test).

Times every step of the design for the paper's two cases and shows how the closed-loop
certificate grows with the number of agents N:

* Case 1 (constant law, Eq. (12)): quadrotors on a path graph, N = 3, 6, 9: one
  bounded-real LMI of size ``nN + (n+q)N + qN + r N`` (no interaction), solved as N
  small ones (exact modal decomposition) and re-checked at full size;
* Case 2 (node-based law, Eqs. (21)-(22)): machines on a complete graph with the paper's
  line weights pattern, N = 3, 4: the certificate holds one LMI per vertex of the
  ``d_i`` box, ``2^N`` of them, each with the interaction block.

Usage: ``python scripts/bench_design_output_coupled.py [--max-n1 9] [--max-n2 4]``.
"""

import argparse
import time

from ft_formation.design import output_coupled_ftc_lmi as s4
from ft_formation.design import output_coupled_ftc_verified as sv
from ft_formation.studies.liu2018 import cases as printed_cases
import numpy as np


def path_laplacian(N):
    """Return the Laplacian of the path 1-2-...-N (unit weights)."""
    adj = np.zeros((N, N))
    for i in range(N - 1):
        adj[i, i + 1] = adj[i + 1, i] = 1.0
    return np.diag(adj.sum(axis=1)) - adj


def case1(N):
    """Return Case 1's verified problem with N quadrotors on a path."""
    pb = printed_cases.case1_problem()
    return s4.OutputCoupledProblem(A=pb.A, B=pb.B, C=pb.C, F=pb.F, laplacian=path_laplacian(N),
                                   g=1.0, Cxc0=pb.Cxc0, Cecx=pb.Cecx, Cecf=pb.Cecf)


def case2(N):
    """Return Case 2's problem with N machines (complete graph, Cauchy-Schwarz bound)."""
    from ft_formation.core.interaction import SinCoupling
    pb = printed_cases.case2_problem()
    w = np.full((N, N), 0.3)
    np.fill_diagonal(w, 0.0)
    ete = SinCoupling(pb.n, w, 0, 1, bound='cauchy_schwarz').ete()
    vals, vecs = np.linalg.eigh(ete)
    E = (vecs * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T
    lap = N * np.eye(N) - np.ones((N, N))
    return s4.OutputCoupledProblem(A=pb.A, B=pb.B, C=pb.C, F=pb.F, laplacian=lap, E=E,
                                   alpha=1.0, Cxc0=pb.Cxc0, Cecx=pb.Cecx, Cecf=pb.Cecf)


def run(label, pb, **kw):
    """Design, print one line per step and the total."""
    start = time.perf_counter()
    res = sv.design_verified(pb, **kw)
    total = time.perf_counter() - start
    print(f'{label}: {"certified" if res.feasible else "NOT certified: " + res.reason}, '
          f'total {total:.2f} s')
    for st in res.steps:
        print(f'    {st.name:<22} {st.status:<10} {st.solver:<18} {st.time_s:7.2f} s  '
              f'LMI sizes {st.sizes[:3]}{" ..." if len(st.sizes) > 3 else ""} '
              f'({len(st.sizes)} inequalities)')
    return res


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--max-n1', type=int, default=9, help='largest N of Case 1')
    parser.add_argument('--max-n2', type=int, default=4, help='largest N of Case 2')
    args = parser.parse_args()
    print('Case 1, constant law (n = 6, q = 3, p = 3)')
    for N in range(3, args.max_n1 + 1, 3):
        run(f'  N = {N}', case1(N))
    print('Case 2, node-based law, d_i in [0, 2] (n = 4, q = 1, p = 2)')
    for N in range(3, args.max_n2 + 1):
        run(f'  N = {N}', case2(N), law='node', decay=3.0, observer_decay=3.0,
            observer_gain_bound=1e4)


if __name__ == '__main__':
    main()
