"""
A first stabilising gain set for a delayed FE/FTC loop, from the plant alone.

The descriptor/Jensen design (``design/delay_dependent_lmi.py``) is a local iteration:
it needs a start at which its analysis LMI is feasible. The paper's gains (46)-(47),
sign-fixed, are one such start; this module makes one without them, so that the design
starts from scratch. The start is a static output injection: ``D_c`` free, ``A_c = -a I``,
``B_c = 0``, ``C_c = 0`` (the compensator states decoupled and stable, for the iteration
to use), with ``D_c`` chosen to minimise the spectral abscissa of the delayed network
loop

    x' = (I (x) A + H (x) B_u D_c C) x + (I (x) A_d) x(t - d)

at the model's delay ``d`` (the rightmost collocation eigenvalue of
:func:`ft_formation.design.delay_roots.spectral_abscissa`). The abscissa is nonsmooth
and nonconvex in the gains; it is minimised by Nelder-Mead from a few fixed points
(deterministic), within ``+-bound`` per entry. The minimum found need not be global:
what the design needs is a start stable with a margin, and the analysis LMI then decides
whether it is one (the caller says so when it is not).

References
----------
J. V. Burke, D. Henrion, A. S. Lewis and M. L. Overton, "HIFOO - a MATLAB package for
fixed-order controller design and H-infinity optimization", IFAC ROCOND 2006 (fixed-order
design by direct search on the spectral abscissa, then on the H-infinity norm);
W. Michiels and S.-I. Niculescu, Stability and Stabilization of Time-Delay Systems, SIAM
2007, Ch. 5 (the spectral abscissa of a delay system and its minimisation over
controller parameters). Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Eqs. (14),
(36) (the loops, whose plant part is the matrix above).

"""

from __future__ import annotations

from dataclasses import dataclass

from ft_formation.design.delay_dependent_lmi import closed_loop
from ft_formation.design.delay_roots import spectral_abscissa
import numpy as np
from scipy.optimize import minimize

__all__ = ['StaticStart', 'plant_loop', 'static_start']

#: Collocation degree of the search (the result is re-checked at ``CHECK_DEGREE``).
SEARCH_DEGREE = 14
CHECK_DEGREE = 40
#: Magnitude of the nonzero entries of the search's starting points.
START_SCALE = 10.0


@dataclass(frozen=True)
class StaticStart:
    """The start's gains (keys ``D C B A``), its abscissa (checked) and how it was found."""

    gains: dict
    abscissa: float
    evaluations: int


def plant_loop(loop, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A_0, A_1)`` of the network loop with the static injection ``D``."""
    _, _, q, m, _ = loop.sizes
    zero = {'D': D, 'C': np.zeros((q, 0)), 'B': np.zeros((0, m)), 'A': np.zeros((0, 0))}
    A_cl, A_dcl = closed_loop(loop, zero)[:2]      # no compensator state: the plant part
    return A_cl, A_dcl


def _starting_points(size: int) -> list[np.ndarray]:
    """Zero, all +s, all -s and the two alternating-sign points (s = START_SCALE)."""
    alternate = START_SCALE * (-1.0) ** np.arange(size)
    return [np.zeros(size), np.full(size, START_SCALE), np.full(size, -START_SCALE),
            alternate, -alternate]


def static_start(loop, delay: float, bound: float = 100.0,
                 compensator_pole: float = 1.0) -> StaticStart:
    """
    Return the static start of the module docstring for a :class:`LoopData` ``loop``.

    Parameters
    ----------
    loop : LoopData
        The loop (``design/delay_dependent_lmi.py``).
    delay : float
        The state delay ``d`` (> 0).
    bound : float
        Largest magnitude of an entry of ``D_c``.
    compensator_pole : float
        ``a`` of ``A_c = -a I``.

    """
    N, n, q, m, _ = loop.sizes
    count = [0]

    def cost(v):
        count[0] += 1
        return spectral_abscissa(*plant_loop(loop, v.reshape(q, m)), delay, SEARCH_DEGREE)

    best = None
    for x0 in _starting_points(q * m):
        found = minimize(cost, x0, method='Nelder-Mead', bounds=[(-bound, bound)] * (q * m),
                         options={'xatol': 1e-3, 'fatol': 1e-5, 'maxiter': 400})
        if best is None or found.fun < best.fun:
            best = found
    D = np.asarray(best.x, float).reshape(q, m)
    abscissa = max(spectral_abscissa(*plant_loop(loop, D), delay, CHECK_DEGREE),
                   -float(compensator_pole))
    gains = {'D': D, 'C': np.zeros((q, n)), 'B': np.zeros((n, m)),
             'A': -float(compensator_pole) * np.eye(n)}
    return StaticStart(gains, abscissa, count[0])
