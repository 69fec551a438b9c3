"""
The record of a run: one array per telemetry group, aligned on the control ticks.

Both shells fill a :class:`Trace` from the same labelled telemetry vectors (the layout of
``msg_schemas/agent_telemetry.yaml``): the offline engine directly, a ROS run from the
bag. Metrics, plots and summaries read only a :class:`Trace`, so a ROS run and an offline
run are measured by the same code.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATE_GROUPS = ('x', 'x_hat', 'h', 'r')
INPUT_GROUPS = ('u_cmd', 'u', 'f_true', 'f_hat')
#: Groups of size n that not every telemetry vector has (older bags): NaN when missing.
OPTIONAL_STATE_GROUPS = ('xi_phys',)


@dataclass
class Trace:
    """
    Arrays of one run, agent-major.

    Attributes
    ----------
    name : str
        Scenario name.
    dt : float
        Control period (s).
    agent_ids : tuple of int
        1-based agent ids; row ``a`` of every per-agent array belongs to ``agent_ids[a]``.
    t : ndarray, shape (K,)
        Scenario time of tick k, ``k * dt``.
    x, x_hat, h : ndarray, shape (N, K, n)
        True state, estimate and formation offset; NaN where a tick is missing.
    r : ndarray, shape (K, n)
        Formation centre.
    u_cmd, u, f_true, f_hat : ndarray, shape (N, K, q)
        Command, applied input, lumped actuator fault and its estimate.
    mode : ndarray, shape (N, K)
        1-based topology mode each agent used (0 where missing).
    used_stamp : list of dict
        Per agent, ``{j: ndarray (K,)}``: stamp of the sample of in-neighbour j in use at
        each tick (NaN when j was not an in-neighbour or nothing had arrived yet).
    coupling : ndarray, shape (N, K), optional
        Neighbour-term weight in force (seed 004: ``d_i(t)`` of Eq. (21) or ``g`` of
        Eq. (12), 0 for the decentralised baseline; 1 for seed 000); NaN where a tick
        did not record it (e.g. a bag of an older version); None for a Trace built by
        hand without it.
    xi_phys : ndarray, shape (N, K, n), optional
        Interaction term of seed 004, Eq. (1), applied to the plant over each period
        (zeros without interaction); NaN / None as ``coupling``.
    links : dict
        ``'j->i'`` to the receiver's link statistics (``core.channel.LinkStats.as_dict``).
    switches : list of tuple
        ``(time, mode)`` of the topology process, 1-based modes.
    meta : dict
        Anything else worth keeping (seed, source: 'offline' or 'ros', ...).

    """

    name: str
    dt: float
    agent_ids: tuple
    t: np.ndarray
    x: np.ndarray
    x_hat: np.ndarray
    h: np.ndarray
    r: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    f_true: np.ndarray
    f_hat: np.ndarray
    mode: np.ndarray
    used_stamp: list
    coupling: np.ndarray | None = None
    xi_phys: np.ndarray | None = None
    links: dict = field(default_factory=dict)
    switches: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        """Return the formation tracking error ``x_i - h_i - r`` (seed 000, Def. 1)."""
        return self.x - self.h - self.r[None, :, :]

    @property
    def n_agents(self) -> int:
        """Return the number of agents."""
        return len(self.agent_ids)


class TraceBuilder:
    """
    Collect labelled telemetry vectors tick by tick into a :class:`Trace`.

    Parameters
    ----------
    name : str
        Scenario name.
    agent_ids : sequence of int
        1-based ids.
    n, q : int
        State and input dimensions.
    dt : float
        Control period (s).
    n_ticks : int
        Number of ticks of the run (ticks beyond it are ignored).

    """

    def __init__(self, name: str, agent_ids, n: int, q: int, dt: float, n_ticks: int):
        self.name = name
        self.agent_ids = tuple(int(a) for a in agent_ids)
        self._row = {a: k for k, a in enumerate(self.agent_ids)}
        self.n, self.q, self.dt, self.n_ticks = n, q, float(dt), int(n_ticks)
        shape_n = (len(self.agent_ids), self.n_ticks, n)
        shape_q = (len(self.agent_ids), self.n_ticks, q)
        self._arrays = {g: np.full(shape_n, np.nan)
                        for g in ('x', 'x_hat', 'h') + OPTIONAL_STATE_GROUPS}
        self._arrays.update({g: np.full(shape_q, np.nan) for g in INPUT_GROUPS})
        self._r = np.full((self.n_ticks, n), np.nan)
        self._mode = np.zeros((len(self.agent_ids), self.n_ticks), dtype=int)
        self._coupling = np.full((len(self.agent_ids), self.n_ticks), np.nan)
        self._used = [{} for _ in self.agent_ids]
        self._index_cache: dict[tuple, dict] = {}

    def _index(self, names: tuple) -> dict:
        """Map each group to the positions of its labels (cached per label tuple)."""
        found = self._index_cache.get(names)
        if found is None:
            found = {}
            for pos, label in enumerate(names):
                group, _, _ = label.partition('.')
                found.setdefault(group, []).append(pos)
            self._index_cache[names] = found
        return found

    def add(self, agent_id: int, names, values) -> bool:
        """Store one telemetry vector; return False if its tick or agent is unknown."""
        row = self._row.get(int(agent_id))
        names = tuple(names)
        values = np.asarray(values, dtype=float)
        index = self._index(names)
        if row is None or 'tick' not in index or len(values) != len(names):
            return False
        tick = int(round(values[index['tick'][0]]))
        if not 0 <= tick < self.n_ticks:
            return False
        for group in ('x', 'x_hat', 'h') + OPTIONAL_STATE_GROUPS + INPUT_GROUPS:
            if group in index:
                self._arrays[group][row, tick] = values[index[group]]
        if 'coupling' in index:
            self._coupling[row, tick] = values[index['coupling'][0]]
        if 'r' in index:
            self._r[tick] = values[index['r']]
        if 'mode' in index:
            self._mode[row, tick] = int(round(values[index['mode'][0]]))
        for pos in index.get('used_stamp', ()):
            j = int(names[pos].split('.', 1)[1])
            series = self._used[row].get(j)
            if series is None:
                series = self._used[row][j] = np.full(self.n_ticks, np.nan)
            series[tick] = values[pos]
        return True

    def build(self, links=None, switches=None, meta=None) -> Trace:
        """Return the :class:`Trace` collected so far."""
        return Trace(
            name=self.name, dt=self.dt, agent_ids=self.agent_ids,
            t=np.arange(self.n_ticks) * self.dt,
            r=self._r, mode=self._mode, used_stamp=self._used, coupling=self._coupling,
            links=dict(links or {}), switches=list(switches or []), meta=dict(meta or {}),
            **self._arrays)
