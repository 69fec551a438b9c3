"""
The paper's claims on seed 002's experiments, each judged on our runs by a written rule.

The paper states peaks and fluctuation counts of the proposed scheme (a) against the
traditional optimal FTC (b) (Figs. 4-15, 18-19; notes_002 Sec. 6.7) and gives no
tolerance. Our rules (the numbers are those of ``report.py``'s ``metrics_of``):

* **ordering**: (a) better than (b) means ``|peak (a)| < (1 - MARGIN) |peak (b)|`` for a
  peak (a difference of rounding is no ordering), fewer fluctuations for a count, a
  smaller fault-induced deviation (by the same margin) for the deviation;
* **magnitude**: a stated value is reproduced when ours is within a factor of
  :data:`FACTOR` of it (``|ours| / |paper|`` in ``[1 / FACTOR, FACTOR]``), same sign;
* no FTC (Fig. 18): its X-velocity peak reproduced in magnitude, and larger than (a)'s
  (``|no FTC| > (1 + MARGIN) |(a)|``).

A verdict is ``holds``, ``fails`` or ``n/a`` (the variant was not run).

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Sec. 4, Figs.
4-19.

"""

from __future__ import annotations

import numpy as np

__all__ = ['FACTOR', 'MARGIN', 'claim_rows', 'outages', 'reproduced']

#: Largest ratio between our value and the paper's that still reproduces it.
FACTOR = 2.0
#: Relative difference below which two of our numbers are not ordered.
MARGIN = 0.05
_COMPONENTS = ('x', 'y', 'vx', 'vy')
#: Channel bound for rebuilding a fault from its checked spec (the scenario checked it).
_ANY_CHANNEL = 1 << 16


def reproduced(ours, paper) -> bool | None:
    """Return the magnitude rule's verdict (None when either value is missing)."""
    if ours is None or paper is None or not np.isfinite(ours) or ours == 0.0:
        return None
    ratio = ours / paper
    return bool(ratio > 0.0 and 1.0 / FACTOR <= ratio <= FACTOR)


def _word(verdict) -> str:
    return 'n/a' if verdict is None else ('holds' if verdict else 'fails')


def claim_rows(numbers: dict, peaks: dict, counts: dict, no_ftc_vx: float,
               with_traditional: bool) -> list[str]:
    """
    Return the verdict table's lines.

    Parameters
    ----------
    numbers : dict
        ``{variant: metrics_of(...) with 'deviation'}`` of the case's runs.
    peaks, counts : dict
        The paper's ``{component: (a, b)}`` peaks and fluctuation counts (b None where
        the paper gives none).
    no_ftc_vx : float
        The paper's no-FTC X-velocity peak (Fig. 18).
    with_traditional : bool
        The case compares (a) with (b) (scenario 1); otherwise magnitude rules only.

    """
    prop = numbers.get('proposed')
    trad = numbers.get('traditional') if with_traditional else None
    none = numbers.get('no_ftc') if with_traditional else None
    rows = ['| claim | rule | ours | verdict |', '|---|---|---|---|']

    def add(claim, rule, ours, verdict):
        rows.append(f'| {claim} | {rule} | {ours} | {_word(verdict)} |')
    for comp in _COMPONENTS:
        pa, pb = peaks[comp]
        if prop is not None:
            add(f'peak e_{comp} of (a) is {pa:g}', f'within x{FACTOR:g} of {pa:g}',
                f"{prop['peak'][comp]:.3g}", reproduced(prop['peak'][comp], pa))
        if trad is not None and pb is not None:
            add(f'peak e_{comp} of (b) is {pb:g}', f'within x{FACTOR:g} of {pb:g}',
                f"{trad['peak'][comp]:.3g}", reproduced(trad['peak'][comp], pb))
            a, b = abs(prop['peak'][comp]), abs(trad['peak'][comp])
            add(f'(a) peaks lower than (b) in e_{comp} ({abs(pa):g} vs {abs(pb):g})',
                f'abs(peak (a)) < {1 - MARGIN:g} abs(peak (b))', f'{a:.3g} vs {b:.3g}',
                bool(a < (1.0 - MARGIN) * b))
            ca, cb = counts[comp]
            na, nb = prop['count'][comp], trad['count'][comp]
            add(f'(a) fluctuates less than (b) in e_{comp} ({ca} vs {cb})',
                'fewer peaks (a) than (b)', f'{na} vs {nb}', bool(na < nb))
    if trad is not None:
        worse = [c for c in _COMPONENTS
                 if not prop['deviation'][c] < (1.0 - MARGIN) * trad['deviation'][c]]
        add('faults disturb (a) less than (b)', f'fault-induced deviation (a) < {1 - MARGIN:g} '
            '(b) in x, y, vx, vy', 'not in ' + ', '.join(worse) if worse else 'in all',
            not worse)
    if none is not None:
        vx = none['peak']['vx']
        add(f'without FTC the X-velocity error reaches about {no_ftc_vx:g} (Fig. 18)',
            f'within x{FACTOR:g} of {no_ftc_vx:g}', f'{vx:.3g}', reproduced(abs(vx), no_ftc_vx))
        add('without FTC the X-velocity error is larger than with (a)',
            f'abs(peak vx, no FTC) > {1 + MARGIN:g} abs(peak vx, (a))',
            f"{abs(vx):.3g} vs {abs(prop['peak']['vx']):.3g}",
            bool(abs(vx) > (1.0 + MARGIN) * abs(prop['peak']['vx'])))
    return rows


def outages(scenario, tol: float = 1e-9) -> list[tuple[int, int, float]]:
    """
    Return ``(agent id, channel, first time)`` of every actuator lost (``rho = 1``).

    Over the scenario's run, on a 0.05 s grid, from its failure-matrix entries.
    """
    from ft_formation.core.faults import fault_from_spec
    grid = np.arange(0.0, scenario.duration + 1e-12, 0.05)
    found = []
    for spec in scenario.faults:
        if spec.get('type') != 'failure':
            continue
        agent0, channel0, fault = fault_from_spec(spec, _ANY_CHANNEL, scenario.seed)
        hits = [t for t in grid if fault.active(float(t)) and
                float(fault.rho(float(t))) >= 1.0 - tol]
        if hits:
            found.append((agent0 + 1, channel0 + 1, float(hits[0])))
    return sorted(found)
