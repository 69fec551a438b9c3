"""
Many seeds of one scenario at once: the offline engine with a leading run axis.

:func:`simulate_batch` runs R seeds of a scenario in lock-step and returns one
:class:`~ft_formation.core.run_trace.Trace` per seed, equal (to rounding, ~1e-15) to what
:func:`ft_formation.core.engine.simulate` returns for that seed alone
(``test/test_batch_engine.py`` checks states, estimates, formation error and link
counters to 1e-9, and that a seed off by one fails the check).

What is shared with the single-run engine, not rewritten:

* set-up: every run's vehicle is built by the vehicle method itself (``plant_error`` and
  the noise generator keyed by ``(seed, agent)``), the observer, controller, offsets and
  links of one template :class:`~ft_formation.core.agent.AgentCore` per agent; the
  switching path of each seed is :func:`~ft_formation.core.engine.switching_path`;
* per tick, the same functions as the single run, called on arrays ``(R, N, ...)``
  (shape-polymorphic: one agent, a team, the runs of a batch): Eq. (7) of seed 000
  (:meth:`FormationController.command_stacked`, a mode per run) and its neighbour sum
  (:func:`~ft_formation.core.controllers.delayed_consensus_tracker.lane_disagreement`),
  the plant step (:func:`~ft_formation.core.plant.propagate`), the faults' own
  ``_apply``, the controller's feed-forward ``psi``, the delay model's ``delay`` and the
  loss model's ``lost``. The observer's predict-correct is the ESO's own
  :meth:`~ft_formation.core.eso.ExtendedStateObserver.update_stacked`: filterpy's two
  steady-state lines on stacked rows (filterpy's filter takes one measurement per call),
  checked against filterpy to 1e-12.

What is left here is the order of one period (that of ``AgentCore.step``: plant output,
observer, Eq. (7), faults, plant step) and the bookkeeping. The link model is the state machine of
:class:`~ft_formation.core.channel.Link` restricted to a release time increasing with
the stamp (a deterministic delay, checked) and a stateless loss: then the pending store
is a prefix of the offered samples and its counters follow from counts (see
:func:`_link_tick`). Which scenarios batch: :func:`batch_support`; the others run
through the process pool of single runs (``core/montecarlo.py``).

References
----------
Yu et al., Drones 2024 (seed 000): Eq. (7) (protocol), Eq. (14) (psi), Sec. 2.4 (delay).

"""

from __future__ import annotations

import time

from ft_formation.core.agent import AgentCore
from ft_formation.core.channel import DOMAIN_LINK
from ft_formation.core.controllers.delayed_consensus_tracker import lane_disagreement
from ft_formation.core.counter_batch import counter_uniforms_array
from ft_formation.core.engine import STATE_BOUND, switching_path, with_seed
from ft_formation.core.faults import Bias, fault_from_spec, LossOfEffectiveness
from ft_formation.core.plant import propagate
from ft_formation.core.registry import lookup
from ft_formation.core.run_trace import Trace, trace_layout
from ft_formation.core.vehicles import VehicleContext
import numpy as np

#: The methods the batch path runs (slot -> names); others use the process pool.
BATCHED_METHODS = {'vehicle': ('linear',), 'observer': ('eso',),
                   'controller': ('delayed_consensus_tracker',), 'allocator': ('direct',)}
#: Fault kinds whose ``_apply`` is elementwise arithmetic and does not depend on the seed.
_BATCHED_FAULTS = (LossOfEffectiveness, Bias)


def batch_support(scenario) -> str | None:
    """Return why ``scenario`` cannot run on the batch path, or None when it can."""
    if not scenario.uniform or trace_layout(scenario) is not None:
        return 'a team of several agent types or with a leader'
    model = scenario.model
    kinds = {'vehicle': model.kind, 'observer': scenario.observer.kind,
             'controller': scenario.controller.kind,
             'allocator': getattr(scenario.allocator, 'kind', 'direct')}
    for slot, name in kinds.items():
        if name not in BATCHED_METHODS[slot]:
            return f'{slot} {name!r} has no batch form'
    if model.delta_A is not None or getattr(model, 'state_bounds', ()):
        return 'a time-varying Delta A or state bounds of the vehicle'
    if scenario.interaction is not None or scenario.disturbance is not None:
        return 'a physical interaction term or a disturbance'
    if scenario.link.delay['type'] not in ('none', 'constant', 'function'):
        return f"a {scenario.link.delay['type']} delay (random per sample)"
    if scenario.link.loss['type'] not in ('none', 'bernoulli'):
        return f"a {scenario.link.loss['type']} loss (a chain with state)"
    for spec in scenario.faults:
        _, _, fault = fault_from_spec(spec, model.q, seed=scenario.seed)
        if not isinstance(fault, _BATCHED_FAULTS):
            return f'a {spec.get("type")} fault'
    return None


class _LinkTopology:
    """Every link of the team, stacked: index l is ``send[l] -> recv[l]``; per-mode weights."""

    def __init__(self, agents, scenario, n_ticks: int):
        self.send, self.recv, self.names = [], [], []
        for agent in agents:
            for j in agent.links:
                self.send.append(j)
                self.recv.append(agent.index)
                self.names.append(f'{j + 1}->{agent.agent_id}')
        self.send, self.recv = np.array(self.send, dtype=int), np.array(self.recv, dtype=int)
        self.dt = scenario.dt
        # The weight of each link per mode (0: not an in-neighbour in that mode).
        self.weight = np.zeros((len(scenario.graphs), len(self.names)))
        for mode, graph in enumerate(scenario.graphs):
            for lane, (j, i) in enumerate(zip(self.send, self.recv)):
                for jj, a_ij in graph.in_neighbours(int(i)):
                    if jj == j:
                        self.weight[mode, lane] = a_ij
        self.active = self.weight != 0.0
        self.incidence_t = np.zeros((scenario.n_agents, len(self.names)))
        self.incidence_t[self.recv, np.arange(len(self.names))] = 1.0
        # Release time of sample seq (stamp seq*dt) by the links' own delay model (one
        # model for every link, links.delay of the scenario).
        stamps = np.arange(n_ticks) * self.dt
        self.link0 = agents[self.recv[0]].links[int(self.send[0])] if self.names else None
        self.release = stamps if self.link0 is None else np.array(
            [float(t) + float(self.link0.delay.delay(float(t), 0.0)) for t in stamps])
        if np.any(np.diff(self.release) <= 0.0):
            raise ValueError('release times do not increase with the stamp')
        self.max_age = self.link0.max_age if self.link0 is not None else None


class _Links:
    """The state of every link of every run (R, L) and the loss decisions of a chunk."""

    def __init__(self, topo: _LinkTopology, seeds, n_ticks: int):
        self.topo = topo
        self.release, self.max_age, self.dt = topo.release, topo.max_age, topo.dt
        self.active = topo.active
        runs, n_links = len(seeds), len(topo.names)
        # Loss decisions: the first counter uniform of (seed, sender, receiver, seq).
        seq = np.arange(n_ticks)
        keys = np.empty((runs, n_links, n_ticks, 5), dtype=np.int64)
        keys[..., 0] = DOMAIN_LINK
        keys[..., 1] = np.asarray(seeds)[:, None, None]
        keys[..., 2] = topo.send[None, :, None]
        keys[..., 3] = topo.recv[None, :, None]
        keys[..., 4] = seq[None, None, :]
        u_loss = counter_uniforms_array(keys.reshape(-1, 5), 2)[:, 0]
        lost = np.zeros(u_loss.shape, dtype=bool)
        if topo.link0 is not None:
            lost = np.broadcast_to(np.asarray(topo.link0.loss.lost(u_loss), dtype=bool),
                                   u_loss.shape)
        lost = lost.reshape(runs, n_links, n_ticks)
        kept = ~lost
        # kept_upto[..., m]: kept samples among seq < m; last_kept[..., m]: the newest.
        self.kept_upto = np.concatenate([np.zeros((runs, n_links, 1), dtype=int),
                                         np.cumsum(kept, axis=-1)], axis=-1)
        newest = np.where(kept, seq, -1)
        self.last_kept = np.concatenate([np.full((runs, n_links, 1), -1),
                                         np.maximum.accumulate(newest, axis=-1)], axis=-1)
        self.dropped = lost.sum(axis=-1)
        shape = (runs, n_links)
        self.cur = np.full(shape, -1)
        self.used = np.zeros(shape, dtype=bool)
        self.expired_flag = np.zeros(shape, dtype=bool)
        self.stats = {key: np.zeros(shape, dtype=int)
                      for key in ('delivered', 'expired', 'discarded')}
        self.delay_sum = np.zeros(shape)
        self.delay_max = np.full(shape, -np.inf)
        self.delay_min = np.full(shape, np.inf)
        self.released = 0


def _link_tick(links: _Links, k: int, now: float, modes: np.ndarray):
    """
    One tick of every link of every run: :meth:`Link.latest` or :meth:`Link.advance`.

    The released samples are the first ``m`` offered ones (release increases with the
    stamp and sample ``k`` is offered after tick ``k``); a kept sample newer than the
    one held replaces it, and the counters move exactly as ``Link`` moves them.
    Returns the seq in use (-1 none) and whether it is usable now, shape (R, L).
    """
    m = min(k, int(np.searchsorted(links.release, now, side='right')))
    fresh = links.kept_upto[..., m] - links.kept_upto[..., links.released]
    links.released = m
    new = fresh > 0
    held_unused = (links.cur >= 0) & ~links.used & ~links.expired_flag
    stats = links.stats
    stats['discarded'] += np.where(new, fresh - 1, 0) + (new & held_unused)
    links.cur = np.where(new, links.last_kept[..., m], links.cur)
    links.used &= ~new
    links.expired_flag &= ~new
    active = links.active[modes]          # (R, L): latest() on these, advance() on others
    valid = active & (links.cur >= 0)
    age = now - links.cur * links.dt
    usable = valid
    if links.max_age is not None:
        old = valid & (age > links.max_age)
        newly = old & ~links.expired_flag
        stats['expired'] += newly
        stats['discarded'] += newly & ~links.used
        links.expired_flag |= newly
        usable = valid & ~old
    first = usable & ~links.used
    stats['delivered'] += first
    delay = np.where(first, age, 0.0)
    links.delay_sum += delay
    links.delay_max = np.where(first, np.maximum(links.delay_max, age), links.delay_max)
    links.delay_min = np.where(first, np.minimum(links.delay_min, age), links.delay_min)
    links.used |= first
    return usable


class BatchPlan:
    """
    What every chunk of a batch shares: template agents and the run-independent series.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        A scenario :func:`batch_support` accepts, with its horizon already set.

    """

    def __init__(self, scenario):
        reason = batch_support(scenario)
        if reason is not None:
            raise ValueError(f'scenario cannot run on the batch path: {reason}')
        self.scenario = scenario
        dt = scenario.dt
        self.n_ticks = n_ticks = int(round(scenario.duration / dt)) + 1
        self.agents = agents = [AgentCore(scenario, i) for i in range(scenario.n_agents)]
        self.vehicle = lookup('vehicle', scenario.model.kind, 'agents.model.type')
        self.law = agents[0].controller.law
        self.bypass_psi = not agents[0].controller.fault_on_feedforward
        self.hist_len = agents[0]._history_len
        # Time functions, the same for every run: offsets, reference, psi per agent, tick.
        n, q = scenario.model.n, scenario.model.q
        self.h = np.empty((n_ticks, scenario.n_agents, n))
        self.r = np.empty((n_ticks, n))
        self.psi = np.empty((n_ticks, scenario.n_agents, q))
        for k in range(n_ticks):
            t = k * dt
            self.r[k] = agents[0].reference(t)
            for i, agent in enumerate(agents):
                self.h[k, i] = agent.offset(t)
                ctrl = agent.controller
                self.psi[k, i] = ctrl.law.psi(self.h[k, i], ctrl.offset.derivative(t),
                                              self.r[k], ctrl.reference.derivative(t))
        self.chains = [[(c, agent.faults.faults(c)) for c in range(q) if agent.faults.faults(c)]
                       for agent in agents]
        self.links = _LinkTopology(agents, scenario, n_ticks)


def simulate_batch(scenario, seeds, progress=None, plan: BatchPlan | None = None) -> list:
    """
    Run ``scenario`` once per seed, all seeds at once; return one Trace per seed.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        A scenario :func:`batch_support` accepts, with its horizon already set.
    seeds : sequence of int
        One run per seed (each below 2**32: the link numbers are keyed by 32-bit words).
    progress : callable, optional
        Called as ``progress(tick, n_ticks)`` about once per simulated second.
    plan : BatchPlan, optional
        The scenario's plan, shared by the chunks of one batch (built when None).

    Returns
    -------
    list of Trace or None
        In seed order; None for a run that left the state bound (rerun it alone with
        the single-run engine: its trace ends at the stop, as there).

    """
    plan = BatchPlan(scenario) if plan is None else plan
    started = time.perf_counter()
    seeds = [int(s) for s in seeds]
    if any(not 0 <= s < 2 ** 32 for s in seeds):
        raise ValueError('the batch path keys its link numbers by 32-bit seeds')
    runs, n_agents, dt = len(seeds), scenario.n_agents, scenario.dt
    n_ticks, agents = plan.n_ticks, plan.agents
    model = scenario.model
    n, q = model.n, model.q
    # Every run's vehicles, built by the vehicle method (plant error, noise stream).
    phi = np.empty((runs, n_agents, n, n))
    gam = np.empty((runs, n_agents, n, q))
    x = np.empty((runs, n_agents, n))
    noise = np.zeros((runs, n_agents, n_ticks, agents[0].plant.p))
    for r, seed in enumerate(seeds):
        for i in range(n_agents):
            plant = plan.vehicle.build(model, VehicleContext(scenario.x0[i], dt, False, seed,
                                                             i))
            phi[r, i], gam[r, i], x[r, i] = plant.Phi, plant.Gamma_u, plant.x
            if plant.noise_std is not None:
                # One standard_normal(p) per tick, drawn here in one call: the same stream.
                noise[r, i] = plant.noise_std * plant._noise_rng.standard_normal(
                    (n_ticks, plant.p))
    cy = agents[0].plant.Cy
    has_noise = agents[0].plant.noise_std is not None
    obs = agents[0].observer
    xa = np.zeros((runs, n_agents, n + q))
    xa[:, :, :n] = np.asarray(scenario.x0, dtype=float)[None]
    law, bypass_psi, hist_len = plan.law, plan.bypass_psi, plan.hist_len
    h, r_ref, psi, chains = plan.h, plan.r, plan.psi, plan.chains
    t_grid = np.arange(n_ticks) * dt
    zero_q = np.zeros((runs, n_agents, q))
    # Switching: each seed's path, as the single run draws it.
    paths = [switching_path(with_seed(scenario, seed)) for seed in seeds]
    modes = np.array([np.asarray(p.modes)[np.searchsorted(p.times, t_grid, side='right') - 1]
                      for p in paths])
    links = _Links(plan.links, seeds, n_ticks)
    topo = plan.links
    # Records of the run: (R, K, N, .) arrays.
    rec = {name: np.empty((runs, n_ticks, n_agents, n)) for name in ('x', 'x_hat')}
    rec.update({name: np.empty((runs, n_ticks, n_agents, q))
                for name in ('u_cmd', 'u', 'f_hat')})
    xi_hist = np.empty((runs, n_ticks, n_agents, n))
    used = np.full((runs, len(topo.names), n_ticks), np.nan)
    stopped = np.full(runs, -1)
    u_prev = np.zeros((runs, n_agents, q))
    every = max(1, int(round(1.0 / dt)))
    run_ix = np.arange(runs)[:, None]
    with np.errstate(all='ignore'):
        for k in range(n_ticks):
            t = k * dt
            mode = modes[:, k]
            y = x @ cy.T + noise[:, :, k] if has_noise else x @ cy.T
            usable = _link_tick(links, k, t, mode)
            if k > 0:
                xa = obs.update_stacked(xa, u_prev, y)
            x_hat, f_hat = xa[:, :, :n], xa[:, :, n:]
            xi = x_hat - h[k][None]
            xi_hist[:, k] = xi
            # Neighbour samples in use: sender's xi at the stamp, own xi at the stamp.
            cur = np.maximum(links.cur, 0)
            own_ok = usable & (k - links.cur < hist_len)
            own = xi_hist[run_ix, cur, topo.recv[None, :]]
            theirs = xi_hist[run_ix, cur, topo.send[None, :]]
            w = np.where(own_ok, topo.weight[mode], 0.0)
            used[:, :, k] = np.where(own_ok, links.cur * dt, np.nan)
            # sum_j a_ij (xi_i(s_j) - xi_j(s_j)) per receiver (absent samples weigh 0).
            dis = lane_disagreement(w, own, theirs, topo.incidence_t)
            e = x_hat - h[k][None] - r_ref[k][None, None]
            base = zero_q if bypass_psi else psi[k][None]
            v = law.command_stacked(mode, e, dis, base, f_hat)
            u = v.copy()
            for i, chain in enumerate(chains):
                for c, faults in chain:
                    value = u[:, i, c]
                    for fault in faults:
                        if fault.active(t):
                            value = fault._apply(value, t)
                    u[:, i, c] = value
            if bypass_psi:
                v = v + psi[k][None]
                u = u + psi[k][None]
            rec['x'][:, k], rec['x_hat'][:, k] = x, x_hat
            rec['u_cmd'][:, k], rec['u'][:, k], rec['f_hat'][:, k] = v, u, f_hat
            x = propagate(phi, gam, x, u)
            u_prev = v
            # The divergence guard of the single-run engine (engine._diverged): a NaN
            # fails the comparison, so "not <= bound" catches it with the overflows.
            bad = ~(np.abs(x) <= STATE_BOUND).all(axis=(1, 2))
            bad |= ~(np.abs(xa[:, :, :n]) <= STATE_BOUND).all(axis=(1, 2))
            stopped[(stopped < 0) & bad] = k
            if progress is not None and k % every == 0:
                progress(k, n_ticks)
    wall = (time.perf_counter() - started) / max(1, runs)
    traces = []
    for r, seed in enumerate(seeds):
        if stopped[r] >= 0:
            traces.append(None)
            continue
        stats = {name: {'sent': n_ticks, 'delivered': int(links.stats['delivered'][r, lane]),
                        'dropped': int(links.dropped[r, lane]),
                        'expired': int(links.stats['expired'][r, lane]),
                        'discarded': int(links.stats['discarded'][r, lane])}
                 for lane, name in enumerate(topo.names)}
        for lane, name in enumerate(topo.names):
            count = stats[name]['delivered']
            stats[name].update(
                delay_mean=links.delay_sum[r, lane] / count if count else None,
                delay_max=float(links.delay_max[r, lane]) if count else None,
                delay_min=float(links.delay_min[r, lane]) if count else None)
        used_stamp = [{} for _ in range(n_agents)]
        for lane in range(len(topo.names)):
            if np.any(np.isfinite(used[r, lane])):
                used_stamp[topo.recv[lane]][int(topo.send[lane]) + 1] = used[r, lane]
        path = paths[r]
        switches = [(float(tt), int(mm) + 1) for tt, mm in zip(path.times, path.modes)
                    if tt <= scenario.duration]
        arrays = {name: np.ascontiguousarray(value[r].transpose(1, 0, 2))
                  for name, value in rec.items()}
        traces.append(Trace(
            name=scenario.name, dt=dt, agent_ids=tuple(a.agent_id for a in agents),
            t=np.arange(n_ticks) * dt, h=np.ascontiguousarray(h.transpose(1, 0, 2)),
            r=r_ref.copy(), f_true=arrays['u'] - arrays['u_cmd'],
            mode=np.repeat(modes[r][None] + 1, n_agents, axis=0),
            used_stamp=used_stamp, coupling=np.ones((n_agents, n_ticks)),
            xi_phys=np.zeros((n_agents, n_ticks, n)), links=stats, switches=switches,
            meta={'source': 'offline-batch', 'seed': seed, 'duration': scenario.duration,
                  'wall_time_s': wall}, **arrays))
    return traces
