"""
Delayed-consensus formation tracker with mode-dependent gains (``delayed_consensus_tracker``).

Protocol (minus signs restored as in notes_000 section 5.1)::

    u_i = -K_a1 (x_i - h_i - r)
          -K_a2 sum_j a_ij [ (x_i(s) - h_i(s)) - (x_j(s) - h_j(s)) ]
          + psi_i - f_hat_i            (the last term only when compensating)

with ``a = sigma(t)`` the active topology mode (0-based here), ``xi_i = x_i - h_i``, and
the feed-forward ``psi_i = B~ (h_i' + r') - B~ A (h_i + r)`` that exists when the
formation is feasible, ``B~' (h' + r' - A (h + r)) = 0`` with ``B~'`` a left annihilator
of ``B``. Neighbours exchange ``xi_j = x_hat_j - h_j``.

Reading of the delayed term: the paper writes one common delay ``e(t - tau(t))``. In the
networked implementation every neighbour sample carries its sender's stamp ``s``
(``s = t - tau_ij(t)``); the receiver pairs the neighbour's ``xi_j(s)`` with *its own*
``xi_i(s)`` looked up in its own history at the same stamp, so each bracket is the
paper's bracket evaluated at the delayed instant. The caller provides both vectors.

Departures from the paper: there ``psi_i`` is added after the fault matrix
(``u^F = F u + psi``, Eq. (7)); here by default ``psi`` is part of the command and passes
through the actuators (and their faults) like the rest of it, which is what a real
actuator does (``fault_on_feedforward: false`` gives Eq. (7) literally). The optional
``- f_hat`` term (fault compensation with an observer estimate) is not in the paper.

Scenario section (``controller``)::

    type: delayed_consensus_tracker     # former name: seed000
    fault_on_feedforward: true          # default
    gains: {design: default, q_weight, r_weight, coupling}   # default: LQR, core/gains.py
         | {K1: ..., K2: ...}           # one (q x n) matrix, or one per mode
         | {file: PATH}                 # a gains file of ``ft-formation design``

Every gain set is checked (``core/gains.check_gains``: every mode and effectiveness
vertex) before use; the formation's feasibility (Eq. (15)) is checked on a time grid.

References
----------
Yu et al., Drones 2024 (seed 000): Eq. (7) (protocol), Eq. (14) (``psi_i``), Eq. (15)
(feasibility), Assumption A2 (``B`` of full column rank), Remark 5 (fault model).

"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ft_formation.core import fields
from ft_formation.core.controllers.base import Controller, ControllerConfig
from ft_formation.core.errors import ConfigError
from ft_formation.core.gains import check_gains, design_default_gains
from ft_formation.core.gains_file import read_gains_at
from ft_formation.core.plant import as_matrix
from ft_formation.core.registry import Method, register
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['DelayedConsensusTracker', 'FormationController', 'METHOD', 'TrackerConfig',
           'feasibility_residual', 'left_annihilator', 'left_inverse']


def _check_model(A: ArrayLike, B: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a = as_matrix(A, 'A')
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f'A must be square, got shape {a.shape}')
    b = as_matrix(B, 'B', rows=n)
    rank = int(np.linalg.matrix_rank(b))
    if rank < b.shape[1]:
        raise ValueError(f'B must have full column rank (seed 000, Assumption A2): '
                         f'rank {rank} < q = {b.shape[1]}')
    return a, b


def left_inverse(B: ArrayLike) -> np.ndarray:
    """
    Return ``B_bar = pinv(B)``, a left inverse of a full-column-rank ``B``.

    Seed 000, Eq. (14) uses any ``B_bar`` with ``B_bar B = I``; the pseudo-inverse is the
    choice of the notes for all examples (``B_bar = B^T`` when ``B`` selects states).

    Raises
    ------
    ValueError
        If ``B`` lacks full column rank.

    """
    b = as_matrix(B, 'B')
    return np.linalg.pinv(_check_model(np.zeros((b.shape[0],) * 2), b)[1])


def left_annihilator(B: ArrayLike) -> np.ndarray:
    """
    Return ``B_tilde``, an orthonormal basis of the left null space of ``B`` (rows).

    ``B_tilde B = 0`` (seed 000, Eq. (15)); ``B_tilde = null_space(B^T)^T``, shape
    ``(n - q, n)``.
    """
    b = as_matrix(B, 'B')
    return scipy.linalg.null_space(b.T).T


def feasibility_residual(A: ArrayLike, B: ArrayLike, h: ArrayLike, hdot: ArrayLike,
                         r: ArrayLike, rdot: ArrayLike) -> float:
    """
    Return the formation-feasibility residual of seed 000, Eq. (15), at one instant.

    ``|| B_tilde (h' + r' - A (h + r)) ||_inf`` with ``B_tilde`` an orthonormal basis of
    the left null space of ``B``. Zero means the formation ``h`` and centre ``r`` can be
    followed exactly by some input (the part ``B_bar (...)`` is supplied by ``psi``).

    Parameters
    ----------
    A, B : array_like
        ``(n, n)`` and ``(n, q)`` agent matrices; ``B`` must have full column rank.
    h, hdot : array_like
        ``(n,)`` or ``(N, n)`` formation offsets and their time derivatives.
    r, rdot : array_like
        ``(n,)`` formation centre and its time derivative.

    Returns
    -------
    float
        The largest absolute entry over all agents (0.0 if ``q = n``).

    Notes
    -----
    The orthonormal basis differs from the notes' selection ``B_tilde`` (e.g. rows
    ``e1, e3`` in Example 1) by an orthogonal transform, so zero is zero but a nonzero
    value may differ by a factor of at most ``sqrt(n - q)``.

    """
    a, b = _check_model(A, B)
    annih = scipy.linalg.null_space(b.T).T
    if annih.shape[0] == 0:
        return 0.0
    drift = (np.asarray(hdot, float) + np.asarray(rdot, float)
             - (np.asarray(h, float) + np.asarray(r, float)) @ a.T)
    return float(np.max(np.abs(drift @ annih.T)))


class FormationController:
    """
    Mode-dependent formation-tracking protocol, seed 000, Eq. (7), psi from Eq. (14).

    Parameters
    ----------
    A, B : array_like
        ``(n, n)`` and ``(n, q)`` agent matrices (``B`` full column rank, seed 000
        Assumption A2).
    K1, K2 : sequence of array_like
        One ``(q, n)`` tracking gain ``K_a1`` and one consensus gain ``K_a2`` per
        topology mode ``a`` (index 0 is mode 1).
    compensate : bool
        Subtract the observer's fault estimate ``f_hat`` from the command.

    Raises
    ------
    ValueError
        Bad shapes (named ``K1[mode 2]`` etc., 1-based), different numbers of ``K1`` and
        ``K2``, or rank-deficient ``B``.

    """

    def __init__(self, A: ArrayLike, B: ArrayLike, K1: Sequence[ArrayLike],
                 K2: Sequence[ArrayLike], compensate: bool = False):
        """Validate the arguments and set up; parameters are on the class."""
        self.A, self.B = _check_model(A, B)
        self.n, self.q = self.B.shape
        self.K1 = _gain_stack(K1, 'K1', self.q, self.n)
        self.K2 = _gain_stack(K2, 'K2', self.q, self.n)
        if self.K1.shape[0] != self.K2.shape[0]:
            raise ValueError(f'K1 has {self.K1.shape[0]} modes but K2 has '
                             f'{self.K2.shape[0]}')
        self.n_modes = self.K1.shape[0]
        self.compensate = bool(compensate)
        self.B_bar = np.linalg.pinv(self.B)
        self._bbar_a = self.B_bar @ self.A
        # (modes, n, q): one product ``e @ K^T`` then serves row vectors of any leading
        # shape: one agent (n,), a team (N, n), the runs of a batch (R, N, n).
        self._K1t = np.ascontiguousarray(self.K1.transpose(0, 2, 1))
        self._K2t = np.ascontiguousarray(self.K2.transpose(0, 2, 1))

    def psi(self, h: ArrayLike, hdot: ArrayLike, r: ArrayLike, rdot: ArrayLike) -> np.ndarray:
        """
        Return the feed-forward ``psi = B_bar (h' + r') - B_bar A (h + r)``, seed 000 Eq. (14).

        Parameters
        ----------
        h, hdot : array_like
            ``(n,)`` for one agent or ``(N, n)`` for all agents.
        r, rdot : array_like
            ``(n,)`` formation centre and its derivative.

        Returns
        -------
        numpy.ndarray
            ``(q,)`` or ``(N, q)``.

        """
        h = np.asarray(h, float)
        r = np.asarray(r, float)
        return ((np.asarray(hdot, float) + np.asarray(rdot, float)) @ self.B_bar.T
                - (h + r) @ self._bbar_a.T)

    @staticmethod
    def disagreement(consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]
                     ) -> np.ndarray | None:
        """
        Return ``sum_j a_ij (xi_i(s_j) - xi_j(s_j))``, or None for no neighbours.

        Parameters
        ----------
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, xi_i(s_j), xi_j(s_j))`` per neighbour sample, ``xi = x - h``.

        """
        if not consensus:
            return None
        weights = np.array([c[0] for c in consensus], dtype=float)
        own = np.array([c[1] for c in consensus], dtype=float)
        theirs = np.array([c[2] for c in consensus], dtype=float)
        return lane_disagreement(weights, own, theirs)

    def command(self, mode: int, e: np.ndarray,
                consensus: Sequence[tuple[float, np.ndarray, np.ndarray]],
                psi: np.ndarray, f_hat: np.ndarray | None) -> np.ndarray:
        """
        Return the actuator command ``u_i`` of seed 000, Eq. (7) (hot path, no checks).

        Parameters
        ----------
        mode : int
            Active topology mode, 0-based.
        e : numpy.ndarray
            ``(n,)`` tracking error ``x_i - h_i - r`` at the current time.
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, xi_i(s_j), xi_j(s_j))`` for every neighbour sample in use, with
            ``xi = x - h`` and ``s_j`` the stamp of neighbour ``j``'s sample; empty if
            no neighbour information is available.
        psi : numpy.ndarray
            ``(q,)`` feed-forward from :meth:`psi`.
        f_hat : numpy.ndarray or None
            ``(q,)`` fault estimate; used only if ``compensate`` (None means zeros).

        Returns
        -------
        numpy.ndarray
            ``(q,)`` command (before actuator faults).

        """
        return self.command_stacked(mode, e, self.disagreement(consensus), psi, f_hat)

    def command_stacked(self, mode, e: np.ndarray, disagreement: np.ndarray | None,
                        psi: np.ndarray, f_hat: np.ndarray | None = None) -> np.ndarray:
        """
        Return Eq. (7) for rows of any leading shape: the one formula of the protocol.

        The single agent (:meth:`command`), a whole team and the runs of a batch
        (``core/batch_engine.py``) all come here.

        Parameters
        ----------
        mode : int or numpy.ndarray of int
            Active topology mode, 0-based; an array gives one mode per leading index
            (the runs of a batch: shape ``(R,)`` for ``e`` of shape ``(R, N, n)``).
        e : numpy.ndarray
            ``(..., n)`` tracking errors.
        disagreement : numpy.ndarray or None
            ``(..., n)`` rows ``sum_j a_ij (xi_i(s_j) - xi_j(s_j))`` (for the delay-free
            case with Laplacian ``L``: ``L @ xi``); None for no neighbour term.
        psi : numpy.ndarray
            ``(..., q)`` feed-forwards (broadcast against the rows).
        f_hat : numpy.ndarray, optional
            ``(..., q)`` fault estimates; used only if ``compensate``.

        Returns
        -------
        numpy.ndarray
            ``(..., q)`` commands.

        """
        u = psi - e @ self._K1t[mode]
        if disagreement is not None:
            u = u - disagreement @ self._K2t[mode]
        if self.compensate and f_hat is not None:
            u = u - f_hat
        return u


def lane_disagreement(weights: np.ndarray, own: np.ndarray, theirs: np.ndarray,
                      incidence: np.ndarray | None = None) -> np.ndarray:
    """
    Return ``sum_j a_ij (xi_i(s_j) - xi_j(s_j))`` over links ("lanes"), seed 000 Eq. (7).

    Parameters
    ----------
    weights : numpy.ndarray
        ``(..., L)`` weight ``a_ij`` per lane (0 for a lane with no sample in use).
    own, theirs : numpy.ndarray
        ``(..., L, n)`` the receiver's and the sender's ``xi`` at the sample's stamp.
    incidence : numpy.ndarray, optional
        ``(N, L)``, 1 where lane ``l`` ends at agent ``i``: the sums of a whole team;
        None sums every lane (one agent's own samples).

    Returns
    -------
    numpy.ndarray
        ``(..., n)``, or ``(..., N, n)`` with ``incidence``.

    """
    terms = weights[..., None] * (own - theirs)
    return terms.sum(axis=-2) if incidence is None else incidence @ terms


def _gain_stack(gains: Sequence[ArrayLike], name: str, q: int, n: int) -> np.ndarray:
    if isinstance(gains, np.ndarray) and gains.ndim == 2:
        raise ValueError(f'{name} must be a sequence of (q, n) matrices, one per mode; '
                         f'wrap a single gain in a list')
    mats = [as_matrix(g, f'{name}[mode {k + 1}]', rows=q, cols=n)
            for k, g in enumerate(gains)]
    if not mats:
        raise ValueError(f'{name} must contain at least one mode')
    return np.stack(mats)


# --------------------------------------------------------------------- the method slot
@dataclass(frozen=True, eq=False, kw_only=True)
class TrackerConfig(ControllerConfig):
    """
    Settings of the tracker (``controller`` section), gains checked.

    Attributes
    ----------
    K1, K2 : list of numpy.ndarray
        One ``(q, n)`` tracking and consensus gain per mode (read-only).
    fault_on_feedforward : bool
        True: the actuator fault also scales ``psi``; False: Eq. (7) literally.

    """

    K1: list
    K2: list
    fault_on_feedforward: bool = True


def _gain_list(value: Any, key: str, q: int, n: int, s: int) -> list[np.ndarray]:
    """Read one ``(q, n)`` matrix for every mode, or a list of one per mode."""
    items = fields.sequence(value, key)
    if items and all(isinstance(r, (list, tuple)) and r and
                     all(isinstance(c, (list, tuple)) for c in r) for r in items):
        fields.sequence(value, key, s, f'gain matrices (one per mode, s={s})')
        return [fields.matrix(items[m], fields.join_key(key, m), rows=q, cols=n,
                              symbol='(q x n)') for m in range(s)]
    mat = fields.matrix(value, key, rows=q, cols=n, symbol='(q x n)')
    return [mat.copy() for _ in range(s)]


def _read_gains_file(spec: Mapping, key: str, model, s: int, base_dir) -> tuple:
    """Read ``controller.gains: {file: PATH}`` (PATH relative to ``base_dir``)."""
    fkey = fields.join_key(key, 'file')
    found, path = read_gains_at(spec['file'], fkey, base_dir, accept=(METHOD.name,))
    try:
        K1s, K2s = found.per_mode('K1'), found.per_mode('K2')
    except ValueError as exc:
        raise ConfigError(fkey, f'gains file {path}: {exc}') from None
    meta = {'scenario': found.scenario, 'method': found.method, 'design': found.meta}
    if len(K1s) != s:
        raise ConfigError(fkey, f'gains file {path} has {len(K1s)} modes, the scenario has '
                          f'{s} graph modes')
    for m, (k1, k2) in enumerate(zip(K1s, K2s)):
        for name, k in (('K1', k1), ('K2', k2)):
            if k.shape != (model.q, model.n):
                raise ConfigError(fkey, f'gains file {path}: modes[{m + 1}].{name} must be '
                                  f'{model.q}x{model.n} (q x n), got {k.shape[0]}x{k.shape[1]}')
    return K1s, K2s, {'file': str(path), **meta}


def _default_design(spec: Mapping, key: str, model, laps: list, vertices: list) -> tuple:
    """Design the default gains (LQR scaled for the worst effectiveness, core/gains.py)."""
    spec = fields.mapping(spec, key, ('design', 'q_weight', 'r_weight', 'coupling'))
    fields.string(spec['design'], fields.join_key(key, 'design'), ('default',))
    options: dict[str, Any] = {}
    for name in ('q_weight', 'r_weight'):
        if name in spec:
            options[name] = fields.real(spec[name], fields.join_key(key, name), lo=0.0,
                                        lo_open=True)
    if 'coupling' in spec:
        ckey = fields.join_key(key, 'coupling')
        options['coupling'] = (fields.vector(spec['coupling'], ckey, len(laps))
                               if isinstance(spec['coupling'], (list, tuple))
                               else fields.real(spec['coupling'], ckey, lo=0.0))
    try:
        return design_default_gains(model.A, model.B, laps, effectiveness=vertices, **options)
    except ValueError as exc:
        raise ConfigError(key, ' '.join(str(exc).split())) from None


def check_formation(ctx) -> None:
    """
    Raise ConfigError unless the formation is feasible on the check grid (Eq. (15)).

    ``B~' (h' + r' - A (h + r)) = 0`` for every agent, within
    ``formation.feasibility_tolerance``.
    """
    model, tol = ctx.model, ctx.formation_tolerance
    for t in ctx.check_grid:
        t = float(t)
        r, rd = ctx.reference(t), ctx.reference.derivative(t)
        hs = np.array([h(t) for h in ctx.offsets])
        hds = np.array([h.derivative(t) for h in ctx.offsets])
        if feasibility_residual(model.A, model.B, hs, hds, r, rd) <= tol:
            continue
        for i, agent in enumerate(ctx.agent_ids()):
            res = feasibility_residual(model.A, model.B, hs[i], hds[i], r, rd)
            if res > tol:
                raise ConfigError(
                    'formation.offsets', f'infeasible formation for agent {agent} at '
                    f't={t:.2f} s: Eq. (15) residual {res:.3g} > {tol:g} '
                    "(h and r must satisfy B~(h'+r'-A(h+r)) = 0)")


def read(section: Any, key: str, ctx) -> TrackerConfig:
    """
    Validate the ``controller`` section of the tracker and check its gains.

    Parameters
    ----------
    section : mapping or None
        The scenario's ``controller`` section (None: all defaults).
    key : str
        Its dotted key (``'controller'``).
    ctx : ft_formation.core.controllers.base.LoadContext
        The rest of the scenario.

    Returns
    -------
    TrackerConfig
        Checked gains and settings.

    Raises
    ------
    ConfigError
        First problem found, with its key; also a rank-deficient ``B`` (Assumption A2) and
        an infeasible formation (Eq. (15)).

    """
    model = ctx.model
    if np.linalg.matrix_rank(model.B) < model.B.shape[1]:
        raise ConfigError('agents.model.B', 'B must have full column rank (seed 000, '
                          'Assumption A2)')
    check_formation(ctx)
    sec = fields.mapping(section if section is not None else {}, key,
                         ('type', 'fault_on_feedforward', 'gains'))
    ff = fields.boolean(sec.get('fault_on_feedforward', True),
                        fields.join_key(key, 'fault_on_feedforward'))
    gkey = fields.join_key(key, 'gains')
    gains = sec.get('gains', {'design': 'default'})
    laps = [g.laplacian() for g in ctx.graphs]
    s = len(ctx.graphs)
    check_key, gains_file = gkey, None
    if isinstance(gains, Mapping) and 'file' in gains:
        spec = fields.mapping(gains, gkey, ('file',), ('file',))
        K1s, K2s, gains_file = _read_gains_file(spec, gkey, model, s, ctx.base_dir)
        source, check_key = 'file', fields.join_key(gkey, 'file')
    elif isinstance(gains, Mapping) and 'design' in gains:
        K1s, K2s = _default_design(gains, gkey, model, laps, ctx.vertices)
        source = 'default_design'
    else:
        spec = fields.mapping(gains, gkey, ('K1', 'K2', 'file'), ('K1', 'K2'))
        K1s = _gain_list(spec['K1'], fields.join_key(gkey, 'K1'), model.q, model.n, s)
        K2s = _gain_list(spec['K2'], fields.join_key(gkey, 'K2'), model.q, model.n, s)
        source = 'scenario'
    # Gains are never trusted (DESIGN.md): always check, designed or given.
    try:
        report = dict(check_gains(model.A, model.B, K1s, K2s, laps, ctx.vertices))
    except ValueError as exc:
        raise ConfigError(check_key, ' '.join(str(exc).split())) from None
    report['effectiveness_vertices'] = [v if np.ndim(v) == 0 else np.asarray(v).tolist()
                                        for v in ctx.vertices]
    return TrackerConfig(kind=METHOD.name, gains_source=source, check=report,
                         gains_file=gains_file, K1=[fields.frozen(k) for k in K1s],
                         K2=[fields.frozen(k) for k in K2s], fault_on_feedforward=ff)


class DelayedConsensusTracker(Controller):
    """
    One agent's tracker: payload ``xi_i = x_hat_i - h_i``, command of Eq. (7).

    Parameters
    ----------
    config : TrackerConfig
        Checked settings.
    ctx : ft_formation.core.controllers.base.AgentContext
        The agent.

    """

    def __init__(self, config: TrackerConfig, ctx):
        """Set up the law; parameters are on the class."""
        model = ctx.model
        self.law = FormationController(model.A, model.B, config.K1, config.K2,
                                       compensate=ctx.compensate)
        self.payload_size = model.n
        self.offset, self.reference = ctx.offset, ctx.reference
        self.fault_on_feedforward = bool(config.fault_on_feedforward)
        self._zero = np.zeros(model.q)

    def payload(self, inp) -> np.ndarray:
        """Return ``xi_i = x_hat_i - h_i`` at ``inp.t``."""
        return inp.x_hat - inp.h

    def command(self, inp, consensus):
        """Return Eq. (7)'s command; with ``fault_on_feedforward: false`` psi bypasses."""
        t = inp.t
        psi = self.law.psi(inp.h, self.offset.derivative(t), inp.r,
                           self.reference.derivative(t))
        e = inp.x_hat - inp.h - inp.r
        if self.fault_on_feedforward:
            return self.law.command(inp.mode, e, consensus, psi, inp.f_hat), None
        # Seed 000, Eq. (7) literally: psi_i bypasses the actuator fault.
        return self.law.command(inp.mode, e, consensus, self._zero, inp.f_hat), psi


METHOD = register(Method(
    kind='controller', name='delayed_consensus_tracker',
    summary='time-varying formation tracking, delayed consensus, mode-dependent gains '
            '(Yu et al., Drones 2024)',
    read=read, build=DelayedConsensusTracker, aliases=('seed000',),
    traits={'payload': 'xi = x_hat - h (n entries)', 'payload_space': 'state'}))
