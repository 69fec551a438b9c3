"""
Physical interaction between agents: the term ``xi_i(x, t)`` of seed 004, Eq. (1).

Seed 004 (Liu, Jiang, Patton, Zhang, IEEE TCNS 2018) models every agent as::

    x_i' = A x_i + B u_i + F f_i + xi_i(x, t),        x = [x_1; ...; x_N]

where ``xi_i`` is a "nonlinear interaction term" (a mechanical interconnection: hinges of
spacecraft, transmission lines of a power grid; Remark 2.1). It depends on the OTHER
agents' TRUE states, so it is a property of the simulated physics: no controller or
observer ever sees it (the UIO of ``core/uio.py`` is decentralised and ignores it, as
Eq. (4)). Assumption 2.2 with Remark 2.1 bounds the stacked term::

    xi^T xi <= x^T E^T E x,            E^T E = L_a (x) C_a^T C_a   (Case 2, notes 5.2.4)

Kinds (scenario key ``interaction.type``):

* ``sin_coupling``: ``xi_i = e_row sum_j w_ij sin(x_i[state] - x_j[state])``, the
  swing-equation coupling of seed 004's Case 2 (three-machine power system). Two
  readings are ours, documented inferences (notes 5.2.4): the paper writes ``xi_i`` as a
  scalar; physically it enters the speed row ``Delta omega`` (``row: 2``); the line
  weights are not the unit communication weights (those violate the printed bound) but
  ``w_ij = -(L_a)_ij``.

:class:`PhysicsInbox` holds the coupled agents' true states by their stamp for one
agent, the same in both shells: the offline engine offers every agent's state at each
tick before stepping, the ROS agent node offers what arrives on
``/agent_<j>/physics_state`` (``msg_schemas/physics_state.yaml``).
"""

from __future__ import annotations

from typing import Mapping, Sequence

from ft_formation.core.plant import as_matrix
import numpy as np
from numpy.typing import ArrayLike

__all__ = ['INTERACTION_KINDS', 'SinCoupling', 'PhysicsInbox', 'bound_report',
           'psd_part', 'BOUND_SLACK']

#: Interaction kinds (scenario ``interaction.type``).
INTERACTION_KINDS = ('sin_coupling',)
#: Assumption 2.2 counts as violated when ``xi^T xi / x^T E^T E x > 1 + BOUND_SLACK``.
BOUND_SLACK = 1e-6
#: Relative eigenvalue threshold below which a direction counts as outside range(E^T E).
_NULL_TOL = 1e-9


def psd_part(M: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(S_+, eig)``: the symmetric part of ``M`` clipped to PSD, and its eigenvalues.

    ``S = (M + M^T) / 2 = V diag(eig) V^T``, ``S_+ = V diag(max(eig, 0)) V^T``. Used for
    seed 004's ``L_a``, which is not symmetric as printed (rows sum to 0, columns do not;
    ``sym(L_a)`` has an eigenvalue of -0.0005, rounding; notes 5.2.4 say to use
    ``sym(L_a)`` clipped to PSD).
    """
    m = np.asarray(M, dtype=float)
    sym = 0.5 * (m + m.T)
    eig, vec = np.linalg.eigh(sym)
    return (vec * np.clip(eig, 0.0, None)) @ vec.T, eig


class SinCoupling:
    """
    ``xi_i = e_row sum_j w_ij sin(x_i[state] - x_j[state])`` (seed 004, Case 2, Eq. (1)).

    Parameters
    ----------
    n : int
        State dimension of one agent.
    weights : array_like
        ``(N, N)`` physical line weights ``w_ij >= 0``, zero diagonal (NOT the
        communication graph).
    state, row : int
        0-based index of the state inside ``sin`` and of the state row the term enters.
    La : array_like or None
        ``(N, N)`` of the bound ``E^T E = L_a (x) C_a^T C_a`` (Assumption 2.2, Remark 2.1);
        None with ``bound='cauchy_schwarz'``.
    Ca : array_like or None
        ``(r, n)`` of the bound; None with ``bound='cauchy_schwarz'``.
    bound : str
        ``'printed'`` (``L_a``, ``C_a`` as given) or ``'cauchy_schwarz'``: the bound
        that provably holds for this term (:meth:`ete`), our departure for designs that
        must rely on Assumption 2.2.

    Raises
    ------
    ValueError
        Bad shapes, indices, or weights.

    """

    kind = 'sin_coupling'

    def __init__(self, n: int, weights: ArrayLike, state: int, row: int,
                 La: ArrayLike | None = None, Ca: ArrayLike | None = None,
                 bound: str = 'printed'):
        """Validate and set up; parameters are on the class."""
        self.n = int(n)
        self.weights = as_matrix(weights, 'weights')
        self.N = self.weights.shape[0]
        if self.weights.shape != (self.N, self.N):
            raise ValueError(f'weights must be square, got shape {self.weights.shape}')
        if np.any(np.diag(self.weights) != 0.0):
            raise ValueError('weights must have a zero diagonal')
        if np.any(self.weights < 0.0):
            raise ValueError('weights must be >= 0')
        for name, value in (('state', state), ('row', row)):
            if not 0 <= int(value) < self.n:
                raise ValueError(f'{name} must be in 1..{self.n}, got {int(value) + 1}')
        self.state, self.row = int(state), int(row)
        if bound not in ('printed', 'cauchy_schwarz'):
            raise ValueError(f"bound must be 'printed' or 'cauchy_schwarz', got {bound!r}")
        self.bound = bound
        if bound == 'printed':
            self.La = as_matrix(La, 'La', rows=self.N, cols=self.N)
            self.Ca = as_matrix(Ca, 'Ca', cols=self.n)
        else:
            # xi_i^2 = (sum_j w_ij sin z_ij)^2 <= (sum_j w_ij) sum_j w_ij z_ij^2 (|sin z| <=
            # |z| and Cauchy-Schwarz), z_ij = x_i[s] - x_j[s]: a quadratic form in x[s].
            r = self.weights.sum(axis=1)
            La_cs = np.zeros((self.N, self.N))
            for i in range(self.N):
                for j in range(self.N):
                    if self.weights[i, j]:
                        e = np.zeros(self.N)
                        e[i], e[j] = 1.0, -1.0
                        La_cs += r[i] * self.weights[i, j] * np.outer(e, e)
            self.La = La_cs
            self.Ca = np.eye(self.n)[[self.state]]
        self._coupled = [tuple(int(j) for j in np.flatnonzero(self.weights[i]))
                         for i in range(self.N)]

    def coupled(self, i: int) -> tuple[int, ...]:
        """Return the 0-based agents ``j`` with ``w_ij != 0`` (agent ``i`` 0-based)."""
        return self._coupled[i]

    def term(self, i: int, x_i: np.ndarray, states: Mapping[int, np.ndarray]) -> np.ndarray:
        """
        Return ``xi_i`` (``(n,)``) from agent ``i``'s state and its coupled agents' states.

        Parameters
        ----------
        i : int
            0-based agent.
        x_i : numpy.ndarray
            ``(n,)`` true state of agent ``i``.
        states : mapping
            0-based ``j`` to the ``(n,)`` true state ``x_j`` for every ``j`` in
            :meth:`coupled` (missing ones contribute nothing).

        """
        out = np.zeros(self.n)
        own = float(x_i[self.state])
        total = 0.0
        for j in self._coupled[i]:
            x_j = states.get(j)
            if x_j is not None:
                total += self.weights[i, j] * np.sin(own - float(x_j[self.state]))
        out[self.row] = total
        return out

    def terms(self, X: ArrayLike) -> np.ndarray:
        """Return every ``xi_i`` as ``(N, n)`` rows from the ``(N, n)`` true states."""
        x = np.asarray(X, dtype=float).reshape(self.N, self.n)
        s = x[:, self.state]
        out = np.zeros((self.N, self.n))
        out[:, self.row] = np.sum(self.weights * np.sin(s[:, None] - s[None, :]), axis=1)
        return out

    def jacobian(self) -> np.ndarray:
        """
        Return ``d xi / d x`` at ``x = 0``, ``(N n, N n)`` (agent-major stacking).

        ``xi ~ (L_w (x) e_row e_state^T) x`` with ``L_w = diag(W 1) - W``, the Laplacian
        of the line weights (``sin z ~ z``).
        """
        lap = np.diag(self.weights.sum(axis=1)) - self.weights
        sel = np.zeros((self.n, self.n))
        sel[self.row, self.state] = 1.0
        return np.kron(lap, sel)

    def ete(self) -> np.ndarray:
        """
        Return the bound ``E^T E = sym(L_a)_+ (x) C_a^T C_a`` of Assumption 2.2, ``(Nn, Nn)``.

        ``sym(L_a)_+`` is the symmetric part of ``L_a`` clipped to PSD (:func:`psd_part`):
        ``E^T E`` must be PSD and the printed ``L_a`` is not symmetric (notes 5.2.4).
        With ``bound='cauchy_schwarz'``, ``L_a = sum_i r_i sum_j w_ij (e_i - e_j)
        (e_i - e_j)^T`` (``r_i = sum_j w_ij``) and ``C_a = e_state^T``: then
        ``xi^T xi <= x^T E^T E x`` holds for every ``x`` (``|sin z| <= |z|``,
        Cauchy-Schwarz), which the printed bound does not.
        """
        return np.kron(psd_part(self.La)[0], self.Ca.T @ self.Ca)


def _ratio(num: float, den: float) -> float | None:
    """Return ``num / den`` (inf for ``den = 0 < num``; None for ``0 / 0``)."""
    scale = 1e-300
    if den > scale:
        return num / den
    return float('inf') if num > scale else None


def bound_report(interaction, seed: int = 0, samples: int = 2000,
                 scales: Sequence[float] = (1e-3, 0.1, 1.0, 3.0)) -> dict:
    """
    Check Assumption 2.2, ``xi^T xi <= x^T E^T E x``, numerically.

    Two searches, both cheap: (a) ``samples`` random stacked states per amplitude in
    ``scales`` (Gaussian directions, ``numpy.random.default_rng(seed)``); (b) the
    worst direction of the linearisation at 0, ``sup x^T J^T J x / x^T E^T E x`` with
    ``J`` = :meth:`SinCoupling.jacobian` (infinite when ``J`` is nonzero on a direction
    where ``E^T E`` vanishes), then the nonlinear ratio along that direction at every
    amplitude. For ``sin_coupling`` the small-amplitude limit is where ``|sin z| / |z|``
    is largest, so (b) is the natural candidate for the worst case.

    Parameters
    ----------
    interaction : SinCoupling
        The interaction with its bound.
    seed : int
        Seed of the random samples.
    samples : int
        Random samples per amplitude.
    scales : sequence of float
        Amplitudes (rad for ``sin_coupling``) of the samples.

    Returns
    -------
    dict
        ``within_bound``, ``max_ratio`` (largest ``xi^T xi / x^T E^T E x`` found; inf
        when ``xi != 0`` where the bound is 0), ``max_ratio_random``,
        ``max_ratio_linearised``, ``worst_direction`` (unit stacked state), the ratio
        along it per amplitude (``worst_direction_ratios``), ``uncovered_gain``
        (``max ||J v||^2`` over unit ``v`` in null(E^T E): what the bound misses to first
        order), ``La_asymmetry`` (``max |L_a - L_a^T|``), ``La_sym_eigenvalues``,
        ``clipped`` (whether clipping changed ``sym(L_a)``), ``samples``, ``seed``,
        ``scales``, ``test`` and ``note``.

    """
    ete = interaction.ete()
    size = ete.shape[0]
    rng = np.random.default_rng(int(seed))
    best_random = 0.0
    for scale in scales:
        xs = rng.standard_normal((int(samples), size)) * float(scale)
        for x in xs:
            xi = interaction.terms(x.reshape(interaction.N, interaction.n)).reshape(-1)
            r = _ratio(float(xi @ xi), float(x @ ete @ x))
            if r is not None:
                best_random = max(best_random, r)
    # Linearised worst direction.
    jac = interaction.jacobian()
    jtj = jac.T @ jac
    w, v = np.linalg.eigh(ete)
    tol = _NULL_TOL * max(1.0, float(np.abs(w).max(initial=0.0)))
    in_range = w > tol
    null = v[:, ~in_range]
    uncovered = 0.0
    if null.shape[1]:
        g_w, g_v = np.linalg.eigh(null.T @ jtj @ null)
        uncovered = float(max(g_w.max(), 0.0))
    if uncovered > tol:
        lin = float('inf')
        worst = null @ g_v[:, -1]
    else:
        t = v[:, in_range] / np.sqrt(w[in_range])
        h_w, h_v = np.linalg.eigh(t.T @ jtj @ t)
        lin = float(max(h_w.max(), 0.0))
        worst = t @ h_v[:, -1]
    worst = worst / np.linalg.norm(worst)
    along = []
    for scale in scales:
        x = worst * float(scale)
        xi = interaction.terms(x.reshape(interaction.N, interaction.n)).reshape(-1)
        r = _ratio(float(xi @ xi), float(x @ ete @ x))
        along.append(None if r is None else float(r))
    found = [best_random, lin] + [r for r in along if r is not None]
    max_ratio = float(max(found))
    la_sym_plus, la_eig = psd_part(interaction.La)
    clipped = bool(np.any(la_eig < 0.0))
    return {
        'test': 'xi^T xi <= x^T E^T E x (seed 004, Assumption 2.2 / Remark 2.1), '
                + ('E^T E = sym(La)_+ (x) Ca^T Ca' if interaction.bound == 'printed' else
                   'E^T E = Cauchy-Schwarz bound of the sin coupling (x) e_s e_s^T'),
        'within_bound': bool(max_ratio <= 1.0 + BOUND_SLACK),
        'max_ratio': max_ratio,
        'max_ratio_random': float(best_random),
        'max_ratio_linearised': lin,
        'worst_direction': [float(c) for c in worst],
        'worst_direction_ratios': dict(zip([float(s) for s in scales], along)),
        'uncovered_gain': uncovered,
        'La_asymmetry': float(np.abs(interaction.La - interaction.La.T).max()),
        'La_sym_eigenvalues': [float(e) for e in la_eig],
        'clipped': clipped,
        'samples': int(samples) * len(scales), 'seed': int(seed),
        'scales': [float(s) for s in scales],
        'note': ('reported, not an error; E^T E uses sym(La) clipped to PSD'
                 + (' (sym(La) had negative eigenvalues)' if clipped else '')),
    }


class PhysicsInbox:
    """
    The true states of the agents physically coupled to one agent, by stamp.

    At tick ``k`` the agent uses, for each coupled ``j``, the newest state with stamp
    ``<= t_k`` (normally exactly ``x_j(t_k)``); when ``j``'s state for ``t_k`` has not
    arrived (a late ROS process), an older one is used and counted as *late*. The
    initial states of the scenario are known to every agent (stamp 0), so tick 0 never
    waits.

    Parameters
    ----------
    sources : sequence of int
        0-based coupled agents.
    x0 : mapping
        0-based ``j`` to the initial state ``x_j(0)``.
    dt : float
        Control period (s); stamps are matched to ticks ``round(stamp / dt)``.

    """

    #: Most states kept per source (older ones than the one in use are dropped anyway).
    MAX_KEPT = 256

    def __init__(self, sources: Sequence[int], x0: Mapping[int, ArrayLike], dt: float):
        """Set up with the initial states at stamp 0; parameters are on the class."""
        self.dt = float(dt)
        self._buf: dict[int, list[tuple[int, np.ndarray]]] = {}
        self.stats: dict[int, dict] = {}
        for j in sources:
            self._buf[int(j)] = [(0, np.array(x0[j], dtype=float))]
            self.stats[int(j)] = {'received': 0, 'used': 0, 'late': 0, 'max_lag_ticks': 0}

    @property
    def sources(self) -> tuple[int, ...]:
        """Return the 0-based coupled agents."""
        return tuple(self._buf)

    def offer(self, j: int, stamp: float, x: np.ndarray) -> bool:
        """Store ``x_j`` stamped ``stamp`` (s); False if ``j`` is not coupled."""
        buf = self._buf.get(int(j))
        if buf is None:
            return False
        k = int(round(float(stamp) / self.dt))
        self.stats[int(j)]['received'] += 1
        entry = (k, np.array(x, dtype=float))
        if buf and k > buf[-1][0]:
            buf.append(entry)
        else:
            pos = next((p for p, (kk, _) in enumerate(buf) if kk >= k), len(buf))
            if pos < len(buf) and buf[pos][0] == k:
                buf[pos] = entry
            else:
                buf.insert(pos, entry)
        if len(buf) > self.MAX_KEPT:
            del buf[:len(buf) - self.MAX_KEPT]
        return True

    def states_at(self, tick: int) -> dict[int, np.ndarray]:
        """Return ``{j: x_j}`` in use at ``tick`` and count the uses (and late ones)."""
        out = {}
        for j, buf in self._buf.items():
            pos = None
            for p in range(len(buf) - 1, -1, -1):
                if buf[p][0] <= tick:
                    pos = p
                    break
            if pos is None:
                continue
            k, x = buf[pos]
            if pos:
                del buf[:pos]
            stats = self.stats[j]
            stats['used'] += 1
            if k < tick:
                stats['late'] += 1
                stats['max_lag_ticks'] = max(stats['max_lag_ticks'], tick - k)
            out[j] = x
        return out
