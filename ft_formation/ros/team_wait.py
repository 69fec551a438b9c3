"""
When the run's clock master may fix the time origin: once the team is up, or on a timeout.

A run's ``t = 0`` is ``start_delay`` after the topology manager fixes it. Fixed when the
manager starts (the behaviour before this module), it comes too early whenever the
other processes take longer to start than the delay: on two loaded cores ten Python
processes took about 7 s to be ready (an agent builds its core, the recorder opens its
bag), so every agent began 3-5 s late and caught up in bursts of up to 248 ticks, and
the recorder missed the first second. The manager therefore waits until every
agent it expects publishes its output (an agent node makes its publisher once its core
is built) and every other node it is told of (the run script names the recorder, which
subscribes once its bag is open) subscribes to the topology topic, or until ``timeout``
s have passed, and only then fixes ``now + start_delay``. ``start_delay`` is left for
discovery between the processes, not for their start-up.

This module holds the rule only (ROS-free, tested offline); the node asks the ROS graph
what is there (``Node.count_publishers``, ``Node.get_subscriptions_info_by_topic``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

__all__ = ['extra_nodes', 'qualified', 'TeamWait']


def extra_nodes(text: str) -> tuple[str, ...]:
    """Return the node names of a comma-separated list, each with its leading ``/``, once."""
    names = []
    for item in text.split(','):
        item = item.strip()
        if item:
            names.append(item if item.startswith('/') else '/' + item)
    return tuple(dict.fromkeys(names))


def qualified(namespace: str, name: str) -> str:
    """Return ``namespace/name`` as ROS prints a node's full name (``/`` + name at root)."""
    return namespace.rstrip('/') + '/' + name


@dataclass
class TeamWait:
    """
    The wait for a team, from its start to the moment the origin may be fixed.

    An agent counts as up once its output topic has a publisher (the agent node makes it
    after its core: whatever the node's name or namespace, and whether it runs alone or
    in a group); any other node by its full name among the topology topic's
    subscribers.

    Attributes
    ----------
    agents : tuple of int
        Agent ids to wait for (1-based).
    nodes : tuple of str
        Full names of further nodes to wait for (``/recorder``).
    timeout : float
        Longest wait (s); 0 or less: do not wait.
    started : float
        When the wait began (s, on the clock that :meth:`check` is given).

    """

    agents: tuple
    nodes: tuple
    timeout: float
    started: float
    seen_agents: set = field(default_factory=set)
    seen_nodes: set = field(default_factory=set)

    def check(self, agents_up: Iterable[int], nodes_up: Iterable[str], now: float) -> bool:
        """Record the agents and nodes now up; return True when the wait is over."""
        self.seen_agents.update(int(i) for i in agents_up if int(i) in self.agents)
        self.seen_nodes.update(name for name in nodes_up if name in self.nodes)
        return not self.missing() or now - self.started >= self.timeout

    def missing_agents(self) -> list[int]:
        """Return the ids of the expected agents not seen up yet, in order."""
        return [i for i in self.agents if i not in self.seen_agents]

    def missing(self) -> list[str]:
        """Return what has not been seen yet (``agent 3``, ``/recorder``), in order."""
        return ([f'agent {i}' for i in self.missing_agents()]
                + [name for name in self.nodes if name not in self.seen_nodes])

    def outcome(self, now: float) -> str:
        """Return one line saying how the wait ended (for the manager's log)."""
        waited = now - self.started
        missing = self.missing()
        total = len(self.agents) + len(self.nodes)
        if not missing:
            return f'team up after {waited:.1f} s ({total} of {total})'
        shown = ', '.join(missing[:5]) + (' ...' if len(missing) > 5 else '')
        return (f'waited {waited:.1f} s (team_wait): {len(missing)} of {total} not up '
                f'({shown}); starting without them')
