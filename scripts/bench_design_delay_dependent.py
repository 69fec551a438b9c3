#!/usr/bin/env python3
"""
Benchmark of the delay-dependent design of seed 001's loops (not a test).

Runs ``design/delay_dependent_lmi.py`` on the paper's example (N = 4 followers, d = 2)
for both loops, started from the sign-fixed gains (``--start type_gains``, the default
here) or from scratch (``--start spectral_search``: the static search of
``design/delay_static_start.py`` first, timed), and prints, per loop: the time of the
start (search and analysis LMI), of the whole design, the certified level per iteration,
the certificate's margins and the rightmost characteristic root of the designed loop at
d = 2 (``design/delay_roots.py``, independent of the LMI). Usage: ``python
scripts/bench_design_delay_dependent.py [--iterations K] [--start S]``.
"""

import argparse
from pathlib import Path
import time

from ft_formation.core.scenario import load_scenario
from ft_formation.design.delay_dependent_fe_ftc_scenario import loops, start_gains
from ft_formation.design.delay_dependent_lmi import analyse, closed_loop, design_loop
from ft_formation.design.delay_fe_ftc_scenario import follower_data
from ft_formation.design.delay_roots import rightmost_roots
from ft_formation.design.delay_static_start import static_start
import numpy as np

SCEN = (Path(__file__).resolve().parents[1] / 'ft_formation' / 'studies' / 'jcse2022'
        / 'scenarios' / 'design_delay_dependent.yaml')


def main() -> None:
    """Time and print the design of both loops."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--iterations', type=int, default=2)
    parser.add_argument('--start', choices=('type_gains', 'spectral_search'),
                        default='type_gains')
    args = parser.parse_args()
    scenario = load_scenario(str(SCEN))
    data = follower_data(scenario)
    kind = next(scenario.agent_type(i) for i in range(scenario.n_agents)
                if scenario.agent_type(i).name == data['type'])
    start = start_gains(kind)
    delay = float(data['model'].delay)
    scratch = args.start == 'spectral_search'
    for name, loop in loops(data['model'], data['H']).items():
        t0 = time.perf_counter()
        if scratch:
            searched = static_start(loop, delay)
            start[name] = searched.gains
            print(f'{name}: static start abscissa {searched.abscissa:.4g} '
                  f'({searched.evaluations} evaluations, {time.perf_counter() - t0:.1f} s)')
        beta, _ = analyse(loop, start[name], delay)
        t1 = time.perf_counter()
        found = design_loop(loop, start[name], delay, 2.0, args.iterations, 0.2,
                            common_scale=scratch)
        t2 = time.perf_counter()
        print(f'{name}: start level {beta:.4g} (start {t1 - t0:.1f} s); design '
              f'{t2 - t1:.1f} s, levels {[round(b, 4) for b in found.history]}')
        A0, A_dx = closed_loop(loop, found.gains)[:2]
        A1 = np.hstack([A_dx, np.zeros((A0.shape[0], A0.shape[0] - A_dx.shape[1]))])
        root = rightmost_roots(A0, A1, delay, count=1, m=20)[0]['root']
        margins = ', '.join(f'{c.name} {c.margin:.2e}' for c in found.checks)
        print(f'  certified {found.beta:.4g}; {margins}; rightmost root {root:.4f}')


if __name__ == '__main__':
    main()
