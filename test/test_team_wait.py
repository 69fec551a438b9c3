"""The rule for when the clock master fixes the origin (``ft_formation/ros/team_wait.py``)."""

from ft_formation.ros.team_wait import extra_nodes, qualified, TeamWait
from hypothesis import given, strategies as st


def test_it_waits_until_every_agent_and_node_is_up():
    wait = TeamWait((1, 2, 3), ('/recorder',), timeout=30.0, started=100.0)
    assert not wait.check([1, 3], ['/agent_1/agent'], 101.0)
    assert wait.missing() == ['agent 2', '/recorder'] and wait.missing_agents() == [2]
    assert not wait.check([2], [], 102.0)               # what was seen stays seen
    assert wait.check([], ['/recorder', '/someone_else'], 103.0)
    assert wait.outcome(103.5) == 'team up after 3.5 s (4 of 4)'


def test_it_gives_up_after_the_timeout_and_names_the_missing():
    wait = TeamWait((1, 2), ('/recorder',), timeout=2.0, started=0.0)
    assert not wait.check([1], [], 1.99)
    assert wait.check([], [], 2.0)
    assert wait.outcome(2.0) == ('waited 2.0 s (team_wait): 2 of 3 not up (agent 2, '
                                 '/recorder); starting without them')


def test_no_wait_with_a_zero_timeout_and_strangers_do_not_count():
    assert TeamWait((1,), (), timeout=0.0, started=5.0).check([], [], 5.0)
    wait = TeamWait((1,), ('/recorder',), timeout=10.0, started=0.0)
    assert not wait.check([7], ['/recorder_2', 'recorder'], 1.0)
    assert wait.missing() == ['agent 1', '/recorder']


def test_names():
    assert extra_nodes(' recorder, /vehicles,,/recorder ') == ('/recorder', '/vehicles')
    assert extra_nodes('') == ()
    assert qualified('/', 'recorder') == '/recorder'
    assert qualified('/agent_3', 'agent') == '/agent_3/agent'


@given(agents=st.sets(st.integers(1, 12)), order=st.permutations(range(1, 13)),
       cut=st.integers(0, 12))
def test_done_exactly_when_all_seen_before_the_timeout(agents, order, cut):
    """Invariant: before the timeout, done iff every expected agent has been seen."""
    wait = TeamWait(tuple(sorted(agents)), (), timeout=1e9, started=0.0)
    done = wait.check(order[:cut], [], 1.0)
    assert done == set(agents).issubset(order[:cut])
