"""
Adaptive sliding-mode formation law of a position loop (controller ``adaptive_sliding_mode``).

Follower ``i`` of a leader-follower formation (leader: the agent whose samples arrive on the
pinning edges ``b_i0``) forms, from the pairs its links deliver (own payload ``P_i - D_i``
and the neighbour's at the neighbour's stamp, Eq. (12))::

    e_i  = sum_j a_ij ((P_i - D_i) - (P_j - D_j))     (j over neighbours and the leader)
    e_i' = sum_j a_ij (v_i - v_j)                     (Eq. (13))
    Z_i  = O_i e_i + e_i'                             (Eq. (15))

and commands (Eq. (19), signs restored in ``../shared/papers/notes_003.md``, Sec. 6)::

    E_i = -G - c d_hat_i - C_i - K_i1 Z_i - varrho_i tanh(Z_i / tau_i) + P_0d''(t)
    u_i = a_hat_i E_i

with ``d_hat_i = K_1d x_hat_4`` of the agent's ``nn_eso`` observer (``c = 1``;
``disturbance_compensation: false`` gives ``c = 0``, the ablation "without ESO"), the
fault estimate ``a_hat_i`` of ``core/fault_adaptation.py`` (Eqs. (38)-(39), driven by
``nu_i = E_i^T Z_i``) and ``C_i`` the term that cancels ``O e'`` in ``Z'`` (Eq. (17)).

**The term C_i, and the departure.** As printed ``C = A^-1 O e'`` with ``A = (L + B) (x)
I_3``: ``C_i = sum_k [(L + B)^-1]_ik O_k e_k'`` needs every follower's error rate and
the whole graph, so the printed law is not distributed.

* ``coupling: distributed`` is our labelled departure: ``C_i = O_i e_i' / (sum_j a_ij)``,
  the diagonal of ``(L + B)`` in place of the inverse (what agent ``i`` forms from its own
  links; exact for a single follower pinned to the leader).
* ``coupling: printed`` is Eq. (19) as printed, over the topics. The formation graph of
  Eq. (12) (``a_ij``, ``b_i0``) is declared in ``formation_graph`` (edges ``[receiver,
  sender]`` or ``[receiver, sender, weight]``, agent ids; the one sender that runs no
  instance of this law is the leader); the communication graph (``graphs``) must also
  carry every link the term needs, checked at load: agent ``i`` must receive the
  velocity ``v_j`` of every follower ``k`` with ``[(L + B)^-1]_ik != 0``, of each of
  their formation neighbours, and the leader's ``v_0`` if one of them is pinned. Each
  ``e_k' = sum_j a_kj (v_k - v_j) + b_k0 (v_k - v_0)`` is then formed by agent ``i``
  from the received samples (each at its sender's stamp: one control period old offline,
  the link delay over ROS; its own velocity current), and every follower knows the whole
  formation graph and every ``O_k`` (global knowledge the printed law needs).

Other choices and departures: ``P_0d''`` (the leader's acceleration, needed by every
follower as printed, including those not pinned) is ``leader_acceleration``: expressions of
``t`` (declared, the paper's Assumption A1), or ``{received_from: LEADER_ID,
time_constant: T}`` (our departure, ``core/leader_acceleration.py``: differenced from the
leader's received velocity, or from the neighbours' where the leader is not received). The
errors use the
neighbours' latest samples (one control period old offline, the link delay over ROS).
``G`` is the observer's ``gravity``. ``a_hat`` is integrated by Euler with clipping
(``core/fault_adaptation.py``). The command is not saturated (the paper has no limit).
``coupling`` in the telemetry is ``a_hat_i``, the adaptive weight of the whole command.

Gain check (reported, then a warning when it fails, since the printed gains must run):
the condition ``K_i1 > (1 / (2 eta^2)) I`` that the proof needs for ``lambda > 0``
(Eq. (46)); Table 2's gains fail it (``K_21``, ``K_31`` have ``0.1`` on z).

References
----------
Zhang et al., Drones 2025, 9(9), 630 (seed 003): Eqs. (11)-(14) (formation errors),
(15)-(17) (sliding variable), (18)-(20) (ideal and adaptive laws, closed loop), (38)-(39)
(fault observer), (46) (the gain condition), Table 2 (gains).

"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any
import warnings

from ft_formation.core import fault_adaptation, fields
from ft_formation.core.controllers.base import Controller, ControllerConfig
from ft_formation.core.errors import ConfigError
from ft_formation.core.leader_acceleration import DeclaredAcceleration, ReceivedAcceleration
from ft_formation.core.position_loop import position_loop_indices
from ft_formation.core.registry import lookup, Method, register
import numpy as np

__all__ = ['AdaptiveSlidingMode', 'AdaptiveSlidingModeConfig', 'METHOD', 'sliding_variable']

COUPLINGS = ('distributed', 'printed')
_KEYS = ('type', 'coupling', 'formation_graph', 'leader_acceleration', 'sliding_gain',
         'reaching_gain', 'switching_gain', 'boundary_layer', 'adaptation',
         'disturbance_compensation')
_ADAPT_KEYS = ('rate', 'leakage', 'eta', 'initial')


def sliding_variable(slope, e, e_dot) -> np.ndarray:
    """Return ``Z = O e + e'`` (Eq. (15)); ``slope`` is the diagonal of ``O`` (q,)."""
    return np.asarray(slope, dtype=float) * np.asarray(e, dtype=float) + np.asarray(e_dot, float)


@dataclass(frozen=True, eq=False, kw_only=True)
class AdaptiveSlidingModeConfig(ControllerConfig):
    """
    Settings, per agent index (0-based) of the agents this controller runs on.

    Attributes
    ----------
    gains : dict
        ``index -> {O, K1, varrho, tau, r, k_a}`` (diagonals as arrays, scalars).
    eta, a0 : float
        Smallest effectiveness (``a_hat <= 1/eta``) and ``a_hat(0)``.
    acceleration : VectorFunction or dict
        ``P_0d''(t)`` (declared), or ``{'leader': index, 'time_constant': T}`` (received).
    compensate_disturbance : bool
        Subtract ``d_hat`` (false: "without ESO").
    coupling_kind : str
        ``'distributed'`` or ``'printed'``.
    formation : FormationGraph or None
        The declared formation graph (``printed`` only).

    """

    gains: dict
    eta: float
    a0: float
    acceleration: Any
    compensate_disturbance: bool
    coupling_kind: str
    formation: Any = None


@dataclass(frozen=True)
class FormationGraph:
    """
    The formation graph of Eq. (12) over the followers (``members``, 0-based) and a leader.

    Attributes
    ----------
    members : tuple of int
        The followers, in the order of ``inverse``.
    leader : int
        The leader's agent index.
    neighbours : dict
        ``follower -> ((j, a_ij), ...)``, the leader among them with ``b_i0``.
    inverse : numpy.ndarray
        ``(L + B)^-1`` over ``members``.
    needs : dict
        ``follower -> sorted agents it must receive from`` (the printed term).

    """

    members: tuple
    leader: int
    neighbours: dict
    inverse: np.ndarray
    needs: dict


def _formation_graph(value: Any, key: str, members: tuple, n_agents: int) -> FormationGraph:
    """Read ``formation_graph: {edges: [...]}``; invert ``L + B`` (one-line errors)."""
    sec = fields.mapping(value, key, ('edges',), ('edges',))
    ekey = fields.join_key(key, 'edges')
    neighbours = {m: [] for m in members}
    leaders = set()
    for k, edge in enumerate(fields.sequence(sec['edges'], ekey)):
        ik = fields.join_key(ekey, k)
        items = fields.sequence(edge, ik)
        if len(items) not in (2, 3):
            raise ConfigError(ik, 'expected [receiver, sender] or [receiver, sender, weight]')
        i = fields.integer(items[0], ik, lo=1, hi=n_agents) - 1
        j = fields.integer(items[1], ik, lo=1, hi=n_agents) - 1
        w = fields.real(items[2], ik, lo=0.0, lo_open=True) if len(items) == 3 else 1.0
        if i not in neighbours or i == j or any(j == jj for jj, _ in neighbours[i]):
            raise ConfigError(ik, 'the receiver must be a follower of this law, the edge '
                              'no self-loop or duplicate')
        if j not in neighbours:
            leaders.add(j)
        neighbours[i].append((j, w))
    if len(leaders) != 1:
        raise ConfigError(ekey, f'expected exactly one leader (a sender that runs no '
                          f'instance of this law), got {len(leaders)}')
    leader = leaders.pop()
    where = {m: r for r, m in enumerate(members)}
    LB = np.zeros((len(members), len(members)))
    for i, items in neighbours.items():
        for j, w in items:
            LB[where[i], where[i]] += w
            if j != leader:
                LB[where[i], where[j]] -= w
    if abs(np.linalg.det(LB)) < 1e-12:
        raise ConfigError(ekey, 'L + B is singular: every follower needs a path from the '
                          'leader (Assumption A3)')
    inverse = np.linalg.inv(LB)
    needs = {}
    for i in members:
        want = set()
        for k in members:
            if abs(inverse[where[i], where[k]]) > 1e-12:
                want.add(k)
                want.update(j for j, _ in neighbours[k])
        want.discard(i)
        needs[i] = tuple(sorted(want))
    return FormationGraph(members, leader, {m: tuple(v) for m, v in neighbours.items()},
                          fields.frozen(inverse), needs)


def _check_links(graph: FormationGraph, graphs: list, key: str) -> None:
    """Refuse a communication graph that lacks a link the printed term needs."""
    for mode, g in enumerate(graphs):
        for i in graph.members:
            have = {j for j, _ in g.in_neighbours(i)}
            missing = [j + 1 for j in graph.needs[i] if j not in have]
            if missing:
                raise ConfigError(f'graphs.modes[{mode + 1}]', f'{key}: coupling printed needs '
                                  f'agent {i + 1} to receive from agents '
                                  f'{", ".join(map(str, missing))} (the term A^-1 O e\')')


def _per_member(value: Any, key: str, members: tuple, size: int | None,
                positive: bool = True) -> dict:
    """Read one value (a number, or ``size`` numbers) shared or one per member agent."""
    count = len(members)

    def one(item, ikey):
        if size is None:
            return fields.real(item, ikey, lo=0.0, lo_open=positive)
        if not isinstance(item, (list, tuple)):
            item = [item] * size
        vec = fields.vector(item, ikey, size)
        if positive and np.any(vec <= 0.0):
            raise ConfigError(ikey, 'every entry must be > 0')
        return vec
    per = (isinstance(value, (list, tuple)) and len(value) == count and
           (size is None or all(isinstance(v, (list, tuple)) for v in value)))
    if size is None and isinstance(value, (list, tuple)) and len(value) != count:
        raise ConfigError(key, f'expected one number or {count} (one per agent of this '
                          f'controller), got {len(value)}')
    if per:
        return {m: one(value[k], fields.join_key(key, k)) for k, m in enumerate(members)}
    shared = one(value, key)
    return {m: shared for m in members}


def _leader_acceleration(value: Any, key: str, q: int, ctx, members: tuple):
    """Read ``leader_acceleration``: q expressions of ``t``, or the received form."""
    if not isinstance(value, dict):
        acc = fields.time_vector(value, key, q, {'N': float(ctx.n_agents)})
        fields.check_finite_on(acc, ctx.check_grid, key, 'leader_acceleration')
        return acc
    sec = fields.mapping(value, key, ('received_from', 'time_constant'), ('received_from',))
    leader = fields.integer(sec['received_from'], fields.join_key(key, 'received_from'), lo=1,
                            hi=ctx.n_agents) - 1
    if leader in members:
        raise ConfigError(fields.join_key(key, 'received_from'), f'agent {leader + 1} runs '
                          'this law: received_from must be the leader')
    tc = fields.real(sec.get('time_constant', 0.0), fields.join_key(key, 'time_constant'),
                     lo=0.0)
    for mode, g in enumerate(ctx.graphs):
        if not any(j == leader for i in members for j, _ in g.in_neighbours(i)):
            raise ConfigError(f'graphs.modes[{mode + 1}]', f'{key}: no follower receives '
                              f'agent {leader + 1} (received_from) in this mode')
    return {'leader': leader, 'time_constant': tc}


def read(section: Any, key: str, ctx) -> AdaptiveSlidingModeConfig:
    """Validate the section (keys in ``params/README.md``); report the gain condition."""
    sec = fields.mapping(section, key, _KEYS, ('type', 'leader_acceleration', 'sliding_gain',
                                               'reaching_gain', 'switching_gain',
                                               'boundary_layer', 'adaptation'))
    model = ctx.model
    try:
        position_loop_indices(model.A, model.B)
    except ValueError as exc:
        raise ConfigError('agents.model', f'{sec["type"]} needs a position loop: {exc}') from None
    obs = lookup('observer', ctx.observer.kind, 'observer.type')
    if not obs.traits.get('disturbance_estimate'):
        raise ConfigError(fields.join_key(key, 'type'), f'{sec["type"]} needs an observer '
                          'with a disturbance estimate (observer.type: nn_eso)')
    q = model.q
    members = tuple(ctx.members) if ctx.members is not None else tuple(range(ctx.n_agents))
    k = lambda name: fields.join_key(key, name)  # noqa: E731
    slope = _per_member(sec['sliding_gain'], k('sliding_gain'), members, q)
    K1 = _per_member(sec['reaching_gain'], k('reaching_gain'), members, q)
    varrho = _per_member(sec['switching_gain'], k('switching_gain'), members, q)
    tau = _per_member(sec['boundary_layer'], k('boundary_layer'), members, q)
    akey = k('adaptation')
    adapt = fields.mapping(sec['adaptation'], akey, _ADAPT_KEYS, ('rate', 'leakage', 'eta'))
    r = _per_member(adapt['rate'], fields.join_key(akey, 'rate'), members, None)
    k_a = _per_member(adapt['leakage'], fields.join_key(akey, 'leakage'), members, None,
                      positive=False)
    eta = fields.real(adapt['eta'], fields.join_key(akey, 'eta'), lo=0.0, lo_open=True, hi=1.0)
    a0 = fields.real(adapt.get('initial', 1.0), fields.join_key(akey, 'initial'), lo=1.0,
                     hi=1.0 / eta)
    acc = _leader_acceleration(sec['leader_acceleration'], k('leader_acceleration'), q, ctx,
                               members)
    coupling = fields.string(sec.get('coupling', 'distributed'), k('coupling'), COUPLINGS)
    compensate = fields.boolean(sec.get('disturbance_compensation', True),
                                k('disturbance_compensation'))
    formation = None
    if coupling == 'printed':
        if 'formation_graph' not in sec:
            raise ConfigError(k('formation_graph'), 'coupling printed needs the formation '
                              'graph of Eq. (12)')
        formation = _formation_graph(sec['formation_graph'], k('formation_graph'), members,
                                     ctx.n_agents)
        _check_links(formation, ctx.graphs, k('coupling'))
    elif 'formation_graph' in sec:
        raise ConfigError(k('formation_graph'), 'only with coupling: printed (the distributed '
                          'law uses the communication graph)')
    gains = {m: {'O': slope[m], 'K1': K1[m], 'varrho': varrho[m], 'tau': tau[m], 'r': r[m],
                 'k_a': k_a[m]} for m in members}
    bound = 1.0 / (2.0 * eta * eta)
    failing = {f'agent {m + 1}': K1[m].tolist() for m in members if np.any(K1[m] <= bound)}
    check = {'condition': 'K_i1 > (1/(2 eta^2)) I (Eq. (46))', 'bound': bound,
             'holds': not failing, 'failing': failing}
    if failing:
        warnings.warn(f'{k("reaching_gain")}: K_i1 > 1/(2 eta^2) I = {bound:g} I fails for '
                      f'{", ".join(failing)} (the proof\'s lambda > 0 does not hold)',
                      stacklevel=2)
    return AdaptiveSlidingModeConfig(kind=sec['type'], gains_source='scenario', check=check,
                                     gains=gains, eta=eta, a0=a0, acceleration=acc,
                                     compensate_disturbance=compensate, coupling_kind=coupling,
                                     formation=formation)


class AdaptiveSlidingMode(Controller):
    """One follower's adaptive sliding-mode formation law (see the module docstring)."""

    def __init__(self, config: AdaptiveSlidingModeConfig, ctx):
        """Take this agent's gains, the observer and the leader's acceleration."""
        g = config.gains[ctx.index]
        self.slope, self.K1, self.varrho, self.tau = g['O'], g['K1'], g['varrho'], g['tau']
        self.r, self.k_a = float(g['r']), float(g['k_a'])
        self.eta = config.eta
        self.a_hat = float(config.a0)
        self.pos, self.vel = position_loop_indices(ctx.model.A, ctx.model.B)
        if isinstance(config.acceleration, dict):
            self.acc = ReceivedAcceleration(config.acceleration['leader'], self.vel, ctx.dt,
                                            config.acceleration['time_constant'])
        else:
            self.acc = DeclaredAcceleration(config.acceleration)
        self.observer = ctx.observer
        self.G = np.asarray(ctx.observer_params['gravity'], dtype=float)
        self.c = 1.0 if config.compensate_disturbance else 0.0
        self.payload_size = ctx.model.n
        self.dt = ctx.dt
        self.index = ctx.index
        self.formation = config.formation
        self.slopes = {m: g['O'] for m, g in config.gains.items()}
        self._printed = (None if self.formation is None
                         else self._printed_arrays(ctx.n_agents))
        self._E = np.zeros(ctx.model.q)
        self._Z = np.zeros(ctx.model.q)
        self._scale()

    @property
    def coupling(self) -> float:
        """Return ``a_hat_i`` (telemetry ``coupling``)."""
        return self.a_hat

    def _scale(self) -> None:
        # The fixed observer models the command's nominal effect u / a_hat (nn_eso).
        setter = getattr(self.observer, 'set_input_scale', None)
        if setter is not None:
            setter(1.0 / self.a_hat)

    def payload(self, inp) -> np.ndarray:
        """Return ``x_hat - h``: position minus offset ``P_i - D_i``, velocity."""
        return inp.x_hat - inp.h

    def errors(self, consensus) -> tuple[np.ndarray, np.ndarray, float]:
        """Return ``(e_i, e_i', sum_j a_ij)`` from the paired samples (Eqs. (12)-(13))."""
        diff = np.zeros(self.payload_size)
        weight = 0.0
        if self.formation is None:
            pairs = [(a_ij, own, theirs) for a_ij, own, theirs in consensus]
        else:       # the declared formation graph weighs the samples, not the links
            got = {s.sender: s for s in consensus}
            pairs = [(w, got[j][1], got[j][2]) for j, w in self.formation.neighbours[self.index]
                     if j in got]
        for a_ij, own, theirs in pairs:
            diff += a_ij * (own - theirs)
            weight += a_ij
        return diff[self.pos], diff[self.vel], weight

    def printed_term(self, inp, consensus) -> np.ndarray:
        """
        Return ``C_i = sum_k [(L + B)^-1]_ik O_k e_k'`` from the received velocities.

        ``e_k' = sum_j a_kj (v_k - v_j)`` over the formation neighbours ``j`` whose
        velocity this agent holds (its own current, the others' received samples); a
        follower ``k`` it holds no velocity of is left out of the sum. On arrays over the
        team (``_printed_arrays``): the hot path of the printed law.
        """
        rows, weights, row_i, slopes = self._printed
        n_vel = len(self.vel)
        V = np.zeros((weights.shape[1], n_vel))
        have = np.zeros(weights.shape[1])
        for s in consensus:
            V[s.sender], have[s.sender] = s[2][self.vel], 1.0
        V[self.index], have[self.index] = inp.x_hat[self.vel], 1.0
        w = weights * have                      # a_kj where j's velocity is held
        e_dot = w.sum(axis=1)[:, None] * V[rows] - w @ V
        gain = row_i * have[rows]               # [(L + B)^-1]_ik where v_k is held
        return (gain[:, None] * slopes * e_dot).sum(axis=0)

    def _printed_arrays(self, n_agents: int):
        """Return ``(members, a_kj (M x N), row i of (L + B)^-1, O_k (M x q))``."""
        graph = self.formation
        members = np.array(graph.members)
        weights = np.zeros((len(members), n_agents))
        for r, k in enumerate(graph.members):
            for j, w in graph.neighbours[k]:
                weights[r, j] = w
        row = np.asarray(graph.inverse[graph.members.index(self.index)], dtype=float)
        slopes = np.array([self.slopes[k] for k in graph.members], dtype=float)
        return members, weights, row, slopes

    def command(self, inp, consensus):
        """Return ``u_i = a_hat_i E_i`` (Eq. (19)), no bypass."""
        e, e_dot, weight = self.errors(consensus)
        Z = sliding_variable(self.slope, e, e_dot)
        if self.formation is not None:
            cancel = self.printed_term(inp, consensus)
        elif weight > 0.0:
            cancel = self.slope * e_dot / weight
        else:
            cancel = np.zeros_like(e_dot)
        E = (-self.G - self.c * self.observer.d_hat - cancel - self.K1 * Z
             - self.varrho * np.tanh(Z / self.tau) + self.acc(inp.t, consensus))
        self._E, self._Z = E, Z
        return self.a_hat * E, None

    def advance(self, inp, consensus) -> None:
        """Integrate ``a_hat`` (Eqs. (38)-(39)) with ``nu = E^T Z`` of this period."""
        nu = float(self._E @ self._Z)
        self.a_hat = fault_adaptation.step(self.a_hat, nu, self.r, self.k_a, self.eta, self.dt)
        self._scale()


METHOD = register(Method(
    kind='controller', name='adaptive_sliding_mode',
    summary='adaptive sliding-mode formation law of a position loop with a_hat = 1/rho',
    read=read, build=AdaptiveSlidingMode,
    traits={'payload': 'x_hat - h (P_i - D_i and velocity)', 'payload_space': 'state'}))
