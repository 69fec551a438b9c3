"""
Seed 000's delayed-consensus H-infinity design driven by a scenario file.

What ``ft-formation design SCENARIO`` runs for the ``design.method`` values of
:data:`~ft_formation.design.delayed_consensus_hinf.THEOREM_METHODS`:
``delayed_consensus_hinf_known_rates`` (Theorem 1, the default),
``delayed_consensus_hinf_rate_bounds`` (Theorem 2) and
``delayed_consensus_hinf_uncertain_faults`` (Theorem 3); the former names
``seed000_theorem1..3`` are aliases. Build the problem from the scenario
(``DelayedConsensusProblem.from_scenario``), solve the theorem's LMIs, re-check them in
numpy, print the gains and write them (``core/gains_file.py``, ``write_gains_file``, for
the ``delayed_consensus_tracker`` controller). Command-line options: ``--theorem`` (1, 2,
3: the method of that theorem), ``--min-gamma`` (one SDP), ``--max-tau`` (bisection),
``--gamma``, ``--tau-bar``, ``--out``; ``--sweep-tau A:B:N`` (the smallest gamma at each
delay bound of a grid, :mod:`ft_formation.design.sweep`, on this machine's processes or,
with ``--cluster``, on Dask) writes a JSON table instead of gains.

References
----------
.. [1] Yu et al., Drones 2024, 8(12), 778 ("seed 000"): Theorems 1-3, gains ``K_a1, K_a2``
   of Eq. (7); ``../shared/papers/notes_000.md``.

"""

from __future__ import annotations

from ft_formation.core.controllers.delayed_consensus_tracker import METHOD as TRACKER
from ft_formation.core.errors import ConfigError
from ft_formation.core.gains_file import write_gains_file
from ft_formation.design import delayed_consensus_hinf as dc
from ft_formation.design.from_scenario import gains_target
from ft_formation.design.registry import register
import numpy as np

__all__ = ['run']

_OPTIONS = ('theorem', 'min_gamma', 'max_tau', 'gamma', 'tau_bar', 'sweep_tau', 'cluster',
            'workers')


def _say(msg: str) -> None:
    print(f'  {msg}', flush=True)


def _print_result(res) -> None:
    """Print the solver, LMI sizes, the numpy re-check and the gains of a feasible design."""
    sizes = res.sizes
    print(f'solver: {res.report.solver} {res.report.status} in {res.report.time_s:.2f} s')
    print(f'LMIs: {sizes["n_lmis"]} ({sizes["n_psi"]} of size {sizes["max_dim"]}), '
          f'{sizes["n_scalar_vars"]} scalar variables'
          + (f', solved as {sizes["reduced_channels"]} identical channel groups'
             if sizes.get('reduced_channels', 1) > 1 else ''))
    print('re-check (smallest eigenvalue margin, numpy, not the solver):')
    for check in res.checks:
        print(f'  {check.name:<28} size {check.size:4d}  margin {check.margin: .4e}  '
              f'{"ok" if check.ok else "FAIL"}')
    for m, (k1, k2) in enumerate(zip(res.K1s, res.K2s)):
        print(f'mode {m + 1}: K1 = {np.array2string(k1, precision=4, suppress_small=True)}')
        print(f'        K2 = {np.array2string(k2, precision=4, suppress_small=True)}')


def _run_sweep(name: str, problem, theorem: int, taus: list, args) -> int:
    """Print and write the table of the smallest gamma over a grid of delay bounds."""
    import contextlib
    import json
    from pathlib import Path
    from ft_formation.core.montecarlo import PoolMapper
    from ft_formation.design import sweep
    out = Path(args.out or f'runs/{name}-tau-sweep.json')
    with contextlib.ExitStack() as stack:
        if args.cluster:
            from ft_formation.cluster import open_mapper
            mapper = stack.enter_context(open_mapper(args.cluster, args.workers))
        else:
            mapper = PoolMapper(args.workers)
        print(f'sweep of tau_bar over {len(taus)} points on a {mapper.name}', flush=True)
        print(f'  {"tau_bar":>9} {"min gamma":>11} {"margin":>11}  solver', flush=True)

        def show(row):
            gamma = f'{row["min_gamma"]:11.5g}' if row['feasible'] else f'{"infeasible":>11}'
            margin = '' if row['margin'] is None else f'{row["margin"]:11.3e}'
            print(f'  {row["tau_bar"]:9.4g} {gamma} {margin:>11}  {row["solver"]} '
                  f'{row["status"]} {row["time_s"]:.1f} s {row["reason"]}'.rstrip(), flush=True)
        rows = sweep.sweep(problem, theorem, taus, mapper, show)
        where = mapper.name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({'scenario': name, 'method': dc.THEOREM_METHODS[theorem],
                               'theorem': theorem, 'mu_bar': problem.mu_bar, 'c4': problem.c4,
                               'where': where, 'points': rows}, indent=1) + '\n')
    print(f'wrote {out}')
    return 0 if any(row['feasible'] for row in rows) else 1


def run(path: str, args) -> int:
    """
    Design delayed-consensus gains for a scenario; print the re-check; write if feasible.

    Parameters
    ----------
    path : str
        Scenario file.
    args : argparse.Namespace
        ``out``, ``theorem``, ``min_gamma``, ``max_tau``, ``gamma``, ``tau_bar``.

    Returns
    -------
    int
        0 written, 1 infeasible (one line, no file).

    Raises
    ------
    ConfigError
        Bad input.

    """
    from ft_formation.core.scenario import load_scenario
    scenario = load_scenario(path)
    spec = dict(scenario.design or {})
    overrides = {'gamma': args.gamma, 'tau_bar': args.tau_bar}
    taus = None
    if getattr(args, 'sweep_tau', None):
        from ft_formation.design.sweep import parse_grid
        taus = parse_grid(args.sweep_tau)
        if args.min_gamma or args.max_tau or args.tau_bar or args.gamma:
            raise ConfigError('--sweep-tau', 'sweeps tau_bar and minimises gamma at each '
                                             'point: not with --min-gamma, --max-tau, '
                                             '--tau-bar, --gamma', path)
        from ft_formation.cluster import check_options
        check_options(args.cluster, args.workers)
        overrides['tau_bar'] = taus[0]          # the grid gives tau_bar, not the file
    if args.theorem:
        overrides['method'] = dc.THEOREM_METHODS[args.theorem]
    problem = dc.DelayedConsensusProblem.from_scenario(scenario, overrides)
    theorem = dc.theorem_of(overrides.get('method') or spec.get('method'), path)
    method = dc.THEOREM_METHODS[theorem]
    if taus is not None:
        return _run_sweep(scenario.name, problem, theorem, taus, args)
    if problem.gamma is None and not args.min_gamma:
        raise ConfigError('design.gamma', 'missing required key (or use --min-gamma)', path)
    print(f'design {scenario.name!r}: {method} (seed 000, Theorem {theorem}), '
          f'N = {problem.n_agents}, n = {problem.n}, q = {problem.q}, '
          f's = {problem.n_modes}, tau_bar = {problem.tau_bar:g}, '
          f'mu_bar = {problem.mu_bar:g}', flush=True)
    if args.max_tau:
        tau, res = dc.max_tau(problem, theorem, lo=0.01, hi=max(4.0 * problem.tau_bar, 1.0),
                              tol=1e-2, progress=_say)
        if tau is None:
            print(f'infeasible: no tau_bar >= 0.01 passes Theorem {theorem}')
            return 1
        print(f'max tau_bar = {tau:.4g} s')
        problem = problem.with_(tau_bar=tau)
    elif args.min_gamma:
        gamma, res = dc.min_gamma(problem, theorem, progress=_say)
        if gamma is None:
            print(f'infeasible: Theorem {theorem} has no solution for any gamma '
                  f'({res.reason})')
            return 1
        problem = problem.with_(gamma=gamma)
    else:
        res = dc.design(problem, theorem, progress=_say)
    if not res.feasible:
        print(f'infeasible: {res.reason}')
        return 1
    _print_result(res)
    out = gains_target(path, scenario.name, spec, args.out)
    record = {'theorem': theorem, 'gamma': float(problem.gamma), 'c4': problem.c4,
              'tau_bar': problem.tau_bar, 'mu_bar': problem.mu_bar,
              'solver': res.report.solver, 'status': res.report.status,
              'time_s': round(res.report.time_s, 3),
              'reduction': res.sizes.get('laplacian_reduction', ''),
              'margins': {c.name: float(c.margin) for c in res.checks}}
    write_gains_file(out, TRACKER.name, modes=[{'K1': k1, 'K2': k2}
                                               for k1, k2 in zip(res.K1s, res.K2s)],
                     scenario=scenario.name, method=method, meta=record)
    print(f'wrote {out}')
    return 0


for _k, _what in ((1, 'known switching rates'),
                  (2, 'switching rates known by their bounds, Eq. (28)'),
                  (3, 'rate bounds and uncertain fault distribution, Remark 5 / Lemma 5')):
    register(dc.THEOREM_METHODS[_k],
             f'delayed-consensus H-inf formation gains K1, K2 per mode; {_what}',
             f'Yu et al., Drones 2024 (seed 000), Theorem {_k}', run,
             'delayed-consensus H-inf', _OPTIONS, aliases=(f'seed000_theorem{_k}',))
