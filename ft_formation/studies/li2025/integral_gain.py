"""
The paper's own gain, its open-loop integral cut at a horizon, against our Riccati gain.

The law of Eq. (29) uses ``Pi = int e^(A^T t) 2Q e^(A t) dt`` with the integration limits
lost; for the nilpotent ``A`` of the integrator chains the integral over ``[0, inf)``
diverges (notes_002 Sec. 4.5), so the scenarios use the Riccati substitute. This module
shows what the paper's gain would do wherever it exists: cut at a horizon ``T`` (the paper
states none; ``lqr_consensus`` ``gain: {integral_horizon: T}``), for each ``T`` of
:data:`HORIZONS`:

* ``||Pi_T||_F`` of the UAV type (``Q = 50 I_12``): notes_002 tabulates 515, 1.28e5,
  8.74e6, 9.36e8 at 1, 5, 10, 20 s (``test/test_li2025_integral_gain.py``);
* the UAV's gain on its x chain (p, v, a, j), ``K_T = R^-1 B^T Pi_T / 2``;
* the slowest pole of the whole team's continuous loop (``team_spectrum.slowest_poles``);
* the spectral radius of the loop as a run samples it (``team_spectrum.sampled_radius``:
  zero-order hold at the scenario's rate, ``e_i`` one period old); above 1 the run
  diverges.

Then it runs the case's proposed scheme with the horizon whose slowest pole is fastest
among those the sampled loop keeps stable, and with the shortest horizon it does not,
beside the Riccati run.

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Eqs. (27)-(29)
(the law and its integral; notes_002 Secs. 3.5 and 4.5).

"""

from __future__ import annotations

from pathlib import Path
import warnings

from ft_formation.core.engine import simulate, with_duration
from ft_formation.core.scenario import load_scenario
from ft_formation.studies.li2025.metrics import metrics_of
from ft_formation.studies.li2025.scenarios_source import scenario_text
from ft_formation.studies.li2025.team_spectrum import sampled_radius, slowest_poles
import numpy as np

__all__ = ['HORIZONS', 'horizon_scenario', 'pick', 'scan', 'section_lines']

#: Horizons of the scan (s).
HORIZONS = (0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 5.0, 10.0, 20.0)


def horizon_scenario(variant: str, horizon: float, directory: Path) -> Path:
    """Write variant ``variant`` (a ``scenarios_source.VARIANTS`` key) with the cut gain."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f'{variant}_integral_{horizon:g}s.yaml'
    path.write_text(scenario_text(variant, horizon), encoding='utf-8')
    return path


def scan(variant: str, directory: Path, horizons=HORIZONS) -> list[dict]:
    """Return one row per horizon: ``T, frobenius, K_x, slowest, radius, path``."""
    rows = []
    for T in horizons:
        path = horizon_scenario(variant, T, directory)
        scenario = load_scenario(path)
        uav = scenario.agent_type(1).controller        # agent 2, UAV1: its P is P_T
        rows.append({'T': T, 'frobenius': float(np.linalg.norm(2.0 * np.asarray(uav.P))),
                     'K_x': np.asarray(uav.K)[0, 0::3],
                     'slowest': slowest_poles(scenario, 1)[0],
                     'radius': sampled_radius(scenario), 'path': path})
    return rows


def pick(rows: list[dict]) -> tuple[dict | None, dict | None]:
    """Return the stable row with the fastest slowest pole, and the first unstable row."""
    stable = [r for r in rows if r['radius'] < 1.0 and r['slowest'].real < 0.0]
    best = min(stable, key=lambda r: r['slowest'].real) if stable else None
    unstable = next((r for r in rows if r['radius'] >= 1.0), None)
    return best, unstable


def _pole(p: complex) -> str:
    return f'{p.real:.3f} +- {abs(p.imag):.3f}j' if abs(p.imag) > 1e-9 else f'{p.real:.3f}'


def _run(path: Path, duration: float) -> tuple:
    """Run a scenario; return it, its trace and when it stopped (None: ran to the end)."""
    scenario = with_duration(load_scenario(path), duration)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)     # the engine's "run stopped"
        trace = simulate(scenario)
    t_end = float(np.asarray(trace.t)[-1])
    return scenario, trace, (t_end if t_end < duration - scenario.dt / 2 else None)


def section_lines(variant: str, riccati, riccati_numbers: dict, out: Path,
                  progress=print) -> list[str]:
    """
    Return the report section: the horizon scan and the runs against the Riccati gain.

    Parameters
    ----------
    variant : str
        The case's proposed scenario (a ``scenarios_source.VARIANTS`` key).
    riccati : Scenario
        That scenario as the report ran it (the Riccati gain).
    riccati_numbers : dict
        Its :func:`metrics_of` numbers.
    out : pathlib.Path
        Report folder; the horizon scenarios are written to ``out/integral_gain/``.
    progress : callable
        Line printer.

    """
    rows = scan(variant, out / 'integral_gain')
    ric_pole = slowest_poles(riccati, 1)[0]
    ric_radius = sampled_radius(riccati)
    lines = ["## The paper's gain: its integral cut at a horizon", '',
             "The paper's gain integral diverges for the integrator chains, and the paper "
             'states no horizon; cut at T s it exists (`lqr_consensus` `gain: '
             '{integral_horizon: T}`, `studies/li2025/integral_gain.py`). Per horizon: the '
             "UAV's ||Pi_T||_F (Q = 50 I), its gain on the x chain (p, v, a, j), the "
             "team's slowest continuous pole, and the spectral radius of the loop at "
             f'{1.0 / riccati.dt:g} Hz as a run samples it (linear and fault-free; above 1 '
             'the run diverges).', '',
             '| gain | UAV norm of Pi_T | UAV K on (x, vx, ax, jx) | slowest pole | '
             'sampled radius |', '|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| integral to {r['T']:g} s | {r['frobenius']:.3g} | "
                     f"{' '.join(f'{k:.3g}' for k in r['K_x'])} | {_pole(r['slowest'])} | "
                     f"{r['radius']:.4f} |")
    K_ric = np.asarray(riccati.agent_type(1).controller.K)[0, 0::3]
    lines.append(f"| Riccati (ours) | - | {' '.join(f'{k:.3g}' for k in K_ric)} | "
                 f'{_pole(ric_pole)} | {ric_radius:.4f} |')
    best, unstable = pick(rows)
    faster = [r['T'] for r in rows if r['radius'] < 1.0 and r['slowest'].real < ric_pole.real]
    lines += ['']
    if best is not None:
        lines.append(
            f"Among the horizons the sampled loop keeps stable, T = {best['T']:g} s gives the "
            f"fastest slowest pole ({best['slowest'].real:.3f}); the Riccati gain's is "
            f'{ric_pole.real:.3f}. ' + (
                f'No horizon of the scan is faster than the Riccati gain (T = '
                f"{rows[0]['T']:g} to {rows[-1]['T']:g} s): cut anywhere there, the paper's "
                'gain makes the team slower than our substitute.' if not faster else
                'Faster than the Riccati gain at T = ' + ', '.join(f'{T:g}' for T in faster)
                + ' s.'))
    if unstable is not None:
        lines.append(f"From T = {unstable['T']:g} s on the gain no longer runs at "
                     f'{1.0 / riccati.dt:g} Hz (sampled radius {unstable["radius"]:.3g}).')
    lines += ['', '| run (proposed scheme, faults of the case) | settling, s | team position '
              'error at the end, m | IAE, m s | stopped (state beyond 1e6) at |',
              '|---|---|---|---|---|']
    lines.append(f"| Riccati (ours) | {_settle(riccati_numbers['settling'])} | "
                 f"{_num(riccati_numbers['final_pos'])} | {_num(riccati_numbers['iae'])} | "
                 '- |')
    for label, row in (('best stable horizon', best), ('first unstable horizon', unstable)):
        if row is None:
            continue
        progress(f"{variant}: offline run with the integral gain cut at {row['T']:g} s")
        scenario, trace, stopped = _run(row['path'], riccati.duration)
        if stopped is None:
            numbers = metrics_of(scenario, trace)
            cells = [_settle(numbers['settling']), _num(numbers['final_pos']),
                     _num(numbers['iae']), '-']
        else:                     # a diverging run has no final error nor IAE to compare
            cells = ['not settled', '-', '-', f'{stopped:.2f} s']
        lines.append(f"| integral to {row['T']:g} s ({label}) | " + ' | '.join(cells) + ' |')
    return lines + ['', 'The horizon scenarios are in `integral_gain/` beside this report '
                    '(`ft-formation simulate FILE` runs one).', '']


def _settle(value) -> str:
    return 'not settled' if value is None else f'{value:.3g}'


def _num(value) -> str:
    if value is None or not np.isfinite(value):
        return 'n/a'
    return f'{value:.3g}'
