"""
The UIO's paper LMI driven by a scenario file: what ``ft-formation design`` runs for it.

A scenario with ``design.method: uio_lmi`` gets the gains ``H, J_1`` of its unknown input
observer from the observer block of seed 004's LMI (15)
(:func:`ft_formation.design.uio_lmi.design_paper`), certified in numpy, written to a
gains file of kind ``uio`` (``core/gains_file.py``) that the scenario's ``observer.file``
reads. The run-time core never solves this LMI.

``design:`` keys: ``method``, ``out`` (gains file, relative to the scenario), ``decay``
(``2 decay P`` on ``He(P M)``, our addition; default 0, the printed LMI), ``gamma``
(``gamma_c``, default 1), ``eps1`` (``eps_1c``, default 100) and ``Ce`` (``(r, n+q)``
weight ``[C_ecx, C_ecf]``, default a row of ones). The agent data: ``agents.model`` ``A``,
``B``, ``Cy`` (the paper's ``C``) and ``observer.F`` (default ``B``).

References
----------
.. [1] C. Liu, B. Jiang, R. J. Patton, K. Zhang, IEEE Transactions on Control of Network
   Systems, 2018 ("seed 004"): Theorem 4.1, LMI (15); Eqs. (3), (4), (7)-(9).

"""

from __future__ import annotations

from typing import Any, Callable

from ft_formation.core.errors import ConfigError
from ft_formation.core.gains_file import write_gains_file
from ft_formation.core.uio_gains import augment, UioDesignError
from ft_formation.design.from_scenario import (design_matrix, gains_target, load_for_design,
                                               plain, positive)
from ft_formation.design.registry import out_and_lines, register
from ft_formation.design.uio_lmi import design_paper
import numpy as np

__all__ = ['METHOD', 'run']

#: The ``design.method`` of this design.
METHOD = 'uio_lmi'
_KEYS = ('method', 'out', 'decay', 'gamma', 'eps1', 'Ce')


def _decay(spec: dict) -> float:
    """Return ``design.decay`` (>= 0; 0 is the printed LMI)."""
    if spec.get('decay', 0.0) in (0, 0.0):
        return 0.0
    return positive(spec, 'decay', 0.0)


def run(path: str, out: str | None = None, say: Callable[[str], Any] = print) -> int:
    """
    Design a scenario's UIO gains by the observer block of LMI (15); write them if certified.

    Parameters
    ----------
    path : str
        Scenario file with ``observer.type: uio`` and ``design.method: uio_lmi``.
    out : str, optional
        Where to write ``H, J1`` (:func:`~ft_formation.design.from_scenario.gains_target`).
    say : callable
        Prints one line of progress.

    Returns
    -------
    int
        0 certified and written, 1 infeasible (one line with the structural cause, no
        file written).

    Raises
    ------
    ConfigError
        Bad input (the CLI turns it into exit code 2).

    """
    scenario, spec = load_for_design(path)
    unknown = sorted(set(spec) - set(_KEYS))
    if unknown:
        raise ConfigError(f'design.{unknown[0]}', 'unknown key; expected one of '
                                                  f'{", ".join(_KEYS)}')
    if scenario.observer.kind != 'uio':
        raise ConfigError('observer.type', f'{METHOD} designs the UIO (observer.type: uio), '
                                           f'got {scenario.observer.kind!r}')
    model, F = scenario.model, scenario.observer.params.get('F')
    try:
        aug = augment(model.A, model.B, model.Cy, F)
    except ValueError as exc:
        raise ConfigError('observer.F', str(exc)) from None
    gamma, eps1 = positive(spec, 'gamma', 1.0), positive(spec, 'eps1', 100.0)
    decay = _decay(spec)
    ce = design_matrix(spec, 'Ce', np.ones((1, aug.n + aug.q)), aug.n + aug.q)
    say(f'design {scenario.name!r}: {METHOD} (seed 004, LMI (15), observer block), '
        f'n = {aug.n}, q = {aug.q}, p = {aug.p}, gamma = {gamma:g}, eps1 = {eps1:g}, '
        f'decay = {decay:g}')
    try:
        H, J1, rep = design_paper(aug, gamma, eps1, ce, decay)
    except UioDesignError as exc:
        say(f'infeasible: {exc.cause}')
        return 1
    say(f'  solver: {rep.solve.solver} {rep.solve.status} in {rep.solve.time_s:.2f} s')
    for check in rep.checks:
        say(f'  {check.name:<28} size {check.size:4d}  margin {check.margin: .4e}  '
            f'{"ok" if check.ok else "FAIL"}')
    target = gains_target(path, scenario.name, spec, out)
    record = {'gamma': gamma, 'eps1': eps1, 'decay': decay, 'Ce': ce.tolist(),
              'solver': rep.solve.solver, 'status': rep.solve.status,
              'margins': {c.name: c.margin for c in rep.checks}}
    write_gains_file(target, scenario.observer.kind, gains={'H': H, 'J1': J1},
                     scenario=scenario.name, method=METHOD, meta=plain(record))
    say(f'wrote {target}')
    return 0


_run_from_cli = out_and_lines(run)
register(METHOD, 'UIO gains H, J1 by the observer block of LMI (15), for observer.file',
         'Liu, Jiang, Patton, Zhang, IEEE TCNS 2018 (seed 004), Theorem 4.1', _run_from_cli,
         'unknown-input observer')
