"""
A deliberately slow controller: the delayed-consensus tracker plus a 50 ms sleep per tick.

Registered as ``slow_tracker`` (through ``FT_FORMATION_PLUGINS``) so that a ROS run at
50 Hz cannot keep up, and the run's headline must say it fell behind real time.

References
----------
The law is ``delayed_consensus_tracker`` (Yu et al., Drones 2024, Eq. (7)) unchanged.

"""

import time

from ft_formation.core.controllers import delayed_consensus_tracker as tracker
from ft_formation.core.registry import Method, register

SLEEP_S = 0.05


class SlowTracker(tracker.DelayedConsensusTracker):
    """The tracker, SLEEP_S slower per command."""

    def command(self, inp, consensus):
        """Sleep, then return the tracker's command."""
        time.sleep(SLEEP_S)
        return super().command(inp, consensus)


register(Method(kind='controller', name='slow_tracker',
                summary='test plugin: the tracker with a 50 ms sleep per tick',
                read=tracker.read, build=SlowTracker), replace=True)
