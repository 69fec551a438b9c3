"""The topology manager's announcement wait (``nodes/topology_manager.next_wait``)."""

from ft_formation.nodes.topology_manager import LONGEST_WAIT, next_wait
from hypothesis import given, strategies as st
import numpy as np


def test_the_wait_ends_lead_before_the_next_switch():
    times = np.array([0.0, 3.0, 3.4])
    assert next_wait(times, 1, 2.5, 0.25) == 0.25
    assert abs(next_wait(times, 2, 2.9, 0.25) - 0.25) < 1e-12


def test_a_long_mode_is_cut_into_calls_and_a_due_switch_comes_at_once():
    times = np.array([0.0, 30.0])
    assert next_wait(times, 1, 0.0, 0.25) == LONGEST_WAIT
    assert next_wait(times, 1, 31.0, 0.25) == 1e-3


def test_none_once_every_switch_is_announced():
    assert next_wait(np.array([0.0, 3.0]), 2, 1.0, 0.25) is None


@given(st.lists(st.floats(0.0, 1e4), min_size=1, max_size=20), st.integers(0, 25),
       st.floats(-10.0, 1e4), st.floats(0.0, 2.0))
def test_the_wait_is_bounded_and_never_overshoots(times, k, t, lead):
    times = np.sort(np.array(times))
    wait = next_wait(times, k, t, lead)
    if k >= len(times):
        assert wait is None
        return
    assert 1e-3 <= wait <= LONGEST_WAIT
    # waking after ``wait`` never passes the announcement time, unless it was already due
    due = times[k] - lead
    assert t + wait <= max(due, t + 1e-3) + 1e-9


def test_a_discovery_server_makes_the_manager_a_super_client():
    from ft_formation.nodes.topology_manager import discovery_environment
    assert discovery_environment({}) == {}
    assert discovery_environment({'ROS_DISCOVERY_SERVER': ' '}) == {}
    assert discovery_environment({'ROS_DISCOVERY_SERVER': '10.0.0.1:11811'}) == {
        'ROS_SUPER_CLIENT': 'TRUE'}
    # The user's own choice is kept.
    assert discovery_environment({'ROS_DISCOVERY_SERVER': '10.0.0.1:11811',
                                  'ROS_SUPER_CLIENT': 'FALSE'}) == {}
