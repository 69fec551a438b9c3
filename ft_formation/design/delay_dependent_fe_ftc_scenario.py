"""
``ft-formation design`` by the delay-dependent functional for the delayed FE/FTC.

A scenario with ``design.method: delay_dependent_fe_ftc`` (the follower type with
observer ``relative_error_fault_observer`` and controller ``dynamic_compensation_ftc``)
gets both gain sets from the descriptor/Jensen design of
``design/delay_dependent_lmi.py`` at the model's delay: the observer's error system
(14) at level ``delta1`` and the FTC loop (36) at level ``gamma1``, each certified in
numpy. The iteration is local and needs a start the analysis LMI accepts at ``d``:
``start: spectral_search`` (the default, from scratch) makes one from the plant alone,
a static output injection of least spectral abscissa
(``design/delay_static_start.py``); ``start: type_gains`` starts from the gains the
follower type holds (the paper's, sign-fixed). One version-2 gains file is written (kind
``dynamic_compensation_ftc``, ``A_f B_f C_f D_f A_k B_k C_k D_k``). Exit codes: 0
written; 1 (one line, no file) when the start is not certified at ``d`` or the level
reached is above the one asked (the line gives the best level found); bad input is a
ConfigError (the CLI's exit code 2).

``design:`` keys: ``method``, ``out``, ``delta1`` (2.5), ``gamma1`` (2), ``iterations``
(2), ``step`` (0.2, the trust region), ``start`` (``spectral_search``) and
``start_bound`` (100, the largest entry the search may give ``D_c``; the iteration then
keeps every entry within the start's largest). The paper's ``delta2`` and ``gamma2`` fix
its functional's ``Q = delta_2 I`` (Theorems 1-2); here ``Q`` and ``R`` are free
variables, so there is no such parameter and the keys are refused as unknown.

References
----------
Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Eqs. (9)-(15) and (36)-(37)
(the loops), Lemma 2 (18) (the level's normalisation), Eq. (45) (``H = L + G``).

"""

from __future__ import annotations

from typing import Any, Callable

from ft_formation.core.errors import ConfigError
from ft_formation.core.gains_file import write_gains_file
from ft_formation.design.delay_dependent_lmi import design_loop, LoopData
from ft_formation.design.delay_fe_ftc_scenario import follower_data
from ft_formation.design.delay_static_start import static_start
from ft_formation.design.from_scenario import gains_target, plain, positive
from ft_formation.design.registry import out_and_lines, register
import numpy as np

__all__ = ['METHOD', 'loops', 'run', 'start_gains']

METHOD = 'delay_dependent_fe_ftc'
_KEYS = ('method', 'out', 'delta1', 'gamma1', 'iterations', 'step', 'start', 'start_bound')
#: Where the iteration starts: from scratch (the plant alone) or the type's gains.
STARTS = ('spectral_search', 'type_gains')


def loops(model, H) -> dict:
    """Return the observer's and the FTC's :class:`LoopData` (seed 001 Eqs. (9), (36))."""
    A, A_d, B, E, F, C = (np.asarray(m, float) for m in (
        model.A, model.A_d, model.B, model.E_fault, model.C, model.Cy))
    n, q, l_ = A.shape[0], E.shape[1], F.shape[1]
    B_w = np.hstack([E, F])
    D_zw = np.block([[np.zeros((n, q + l_))], [np.eye(q), np.zeros((q, l_))]])
    observer = LoopData(A, A_d, -E, B_w, C, np.vstack([np.eye(n), np.zeros((q, n))]),
                        np.vstack([np.zeros((n, q)), -np.eye(q)]), D_zw, H)
    ftc = LoopData(A, A_d, B, B_w, C, np.eye(n), np.zeros((n, B.shape[1])),
                   np.zeros((n, q + l_)), H)
    return {'observer': observer, 'FTC': ftc}


def start_gains(kind) -> dict:
    """Return the follower type's gains as ``{'observer': K, 'FTC': K}`` (keys D C B A)."""
    params = kind.observer.params
    obs = {k: np.asarray(params[f'{k}_f'], float) for k in 'DCBA'}
    ctrl = {k: np.asarray(getattr(kind.controller, f'{k}_k'), float) for k in 'DCBA'}
    return {'observer': obs, 'FTC': ctrl}


def _integer(spec, key, default, low):
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f'design.{key}', f'must be an integer >= {low}, got {value!r}')
    return value


def run(path: str, out: str | None = None, say: Callable[[str], Any] = print,
        start: str | None = None) -> int:
    """
    Design, certify and write both gain sets (module docstring); return 0 or 1.

    ``start`` (``--start``) overrides ``design.start``.
    """
    from ft_formation.core.scenario import load_scenario
    scenario = load_scenario(path)
    spec = dict(scenario.design or {})
    if start is not None:
        spec['start'] = start
    unknown = sorted(set(spec) - set(_KEYS))
    if unknown:
        raise ConfigError(f'design.{unknown[0]}', f'unknown key; expected one of '
                                                  f'{", ".join(_KEYS)}')
    levels = {'observer': positive(spec, 'delta1', 2.5), 'FTC': positive(spec, 'gamma1', 2.0)}
    iterations = _integer(spec, 'iterations', 2, 0)
    step = positive(spec, 'step', 0.2)
    if step > 1.0:
        raise ConfigError('design.step', f'must be <= 1 (a fraction), got {step}')
    how = spec.get('start', STARTS[0])
    if how not in STARTS:
        raise ConfigError('design.start', f'must be one of {", ".join(STARTS)}, got {how!r}')
    bound = positive(spec, 'start_bound', 100.0)
    data = follower_data(scenario)
    model, H = data['model'], data['H']
    delay = float(model.delay)
    say(f'design {scenario.name!r}: {METHOD}, N = {H.shape[0]} followers, d = {delay:g}, '
        f'delta1 = {levels["observer"]:g}, gamma1 = {levels["FTC"]:g}, {iterations} '
        f'iteration(s), trust region {step:g}, start {how}')
    the_loops = loops(model, H)
    if how == 'type_gains':
        kind = next(scenario.agent_type(i) for i in range(scenario.n_agents)
                    if scenario.agent_type(i).name == data['type'])
        try:
            start = start_gains(kind)
        except (AttributeError, KeyError, TypeError):
            raise ConfigError('agents.types', f'{METHOD}: the follower type needs the '
                                              'observer relative_error_fault_observer and the '
                                              'controller dynamic_compensation_ftc with gains '
                                              '(start: type_gains)') from None
    else:
        start = {}
        for name, loop in the_loops.items():
            found = static_start(loop, delay, bound)
            say(f'  {name}: static start D_c = {np.round(found.gains["D"], 4).tolist()}, '
                f'spectral abscissa {found.abscissa:.4g} at d = {delay:g} '
                f'({found.evaluations} evaluations)')
            start[name] = found.gains
    results = {}
    for name, loop in the_loops.items():
        found = design_loop(loop, start[name], delay, levels[name], iterations, step,
                            say=lambda line, name=name: say(f'  {name}: {line}'),
                            common_scale=how != 'type_gains')
        if found is None:
            say(f'infeasible: {name}: the starting gains are not certified at d = {delay:g}')
            return 1
        margins = ', '.join(f'{c.name} {c.margin:.3e}' for c in found.checks)
        say(f'  {name}: certified level {found.beta:.4g} (asked {levels[name]:g}); {margins}')
        if found.beta > levels[name]:
            say(f'infeasible: {name}: best certified level {found.beta:.4g} > '
                f'{levels[name]:g} at d = {delay:g}')
            return 1
        results[name] = found
    gains = {f'{k}_f': v for k, v in results['observer'].gains.items()}
    gains.update({f'{k}_k': v for k, v in results['FTC'].gains.items()})
    target = gains_target(path, scenario.name, spec, out)
    record = {'delta1': levels['observer'], 'gamma1': levels['FTC'], 'delay': delay,
              'start': how, 'start_gains': {k: {m: v.tolist() for m, v in g.items()}
                                            for k, g in start.items()},
              'H': H.tolist(), 'level': {k: r.beta for k, r in results.items()},
              'history': {k: r.history for k, r in results.items()},
              'margins': {f'{k}: {c.name}': c.margin for k, r in results.items()
                          for c in r.checks}}
    order = ('A_f', 'B_f', 'C_f', 'D_f', 'A_k', 'B_k', 'C_k', 'D_k')
    write_gains_file(target, 'dynamic_compensation_ftc', gains={k: gains[k] for k in order},
                     scenario=scenario.name, method=METHOD, meta=plain(record))
    say(f'wrote {target}')
    return 0


def _run_from_cli(path: str, args) -> int:
    """``ft-formation design``: :func:`run` with ``--out`` and ``--start``."""
    return out_and_lines(lambda p, out, say: run(p, out, say, start=args.start))(path, args)


register(METHOD, 'observer (A_f..D_f) and FTC (A_k..D_k) gains of the delayed leader-follower '
                 'FE/FTC by a delay-dependent (descriptor/Jensen) functional, gains direct',
         'seed 001 (J. Control Sci. Eng. 2022) loops (14), (36); Fridman-Shaked 2002',
         _run_from_cli, 'delayed fault estimation / FTC', options=('start',))
