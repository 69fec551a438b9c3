"""Lag statistics (report/lag_window.py) and where they are read (issue 12)."""

import math

from ft_formation.report.lag_window import LagWindow
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def test_the_figures_of_a_known_set_of_lags():
    window = LagWindow(dt=0.01)
    for lag in (0.004, 0.002, 0.02, 0.01, float('nan'), float('inf')):
        window.add(lag)
    stats = window.stats()
    # Non-finite lags are not counted; 0.01 is not above a period of 0.01, 0.02 is.
    assert stats['messages'] == 4 and stats['above_dt'] == 1
    assert stats['p50_s'] == pytest.approx(0.007) and stats['max_s'] == 0.02
    assert stats['p99_s'] == pytest.approx(np.percentile([0.004, 0.002, 0.02, 0.01], 99))


def test_an_empty_window_says_none():
    stats = LagWindow(0.02).stats()
    assert stats == {'messages': 0, 'p50_s': None, 'p99_s': None, 'max_s': None,
                     'above_dt': 0}
    assert LagWindow(0.02).diagnostic_values('x')['x.p99_s'] == 'nan'


def test_percentiles_forget_what_left_the_window_but_the_maximum_does_not():
    """A burst long ago leaves p99 (last ``size`` lags) and stays in ``max_s``."""
    window = LagWindow(0.02, size=10)
    for _ in range(10):
        window.add(1.0)
    for _ in range(10):
        window.add(0.001)
    stats = window.stats()
    assert stats['p99_s'] == pytest.approx(0.001) and stats['max_s'] == 1.0
    assert stats['messages'] == 20 and stats['above_dt'] == 10


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 5.0), max_size=60), st.integers(1, 20))
def test_the_statistics_are_numpy_s_over_the_last_lags(lags, size):
    window = LagWindow(0.02, size=size)
    for lag in lags:
        window.add(lag)
    stats = window.stats()
    assert stats['messages'] == len(lags)
    if not lags:
        return
    last = lags[-size:]
    assert stats['p50_s'] == pytest.approx(float(np.percentile(last, 50)))
    assert stats['p99_s'] == pytest.approx(float(np.percentile(last, 99)))
    assert stats['p50_s'] <= stats['p99_s'] <= stats['max_s'] == max(lags)
    assert stats['above_dt'] == sum(lag > 0.02 for lag in lags)


def test_an_agent_measures_the_lag_of_what_its_neighbours_send():
    """Receive time minus stamp, for every well-formed sample (none for a malformed one)."""
    from sensor_msgs.msg import JointState
    from test_fuzz_inputs import Agent, EXAMPLE1, START, T_NOW
    agent = Agent(EXAMPLE1, 1)
    for age in (0.03, 0.05, 3.0):
        stamp = START + T_NOW - age
        msg = JointState(name=agent.inputs.names_out, position=[0.0] * 4)
        msg.header.frame_id = 'agent_4'
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(stamp % 1 * 1e9)
        agent.inputs.on_output(4, msg)
    msg.header.frame_id = 'agent_3'                   # malformed: not a lag of anything
    agent.inputs.on_output(4, msg)
    stats = agent.inputs.exchange_lag.stats()
    assert agent.drops == {'unknown_sender': 1} and agent.used == 3
    assert stats['messages'] == 3
    assert stats['p50_s'] == pytest.approx(0.05, abs=1e-6)
    assert stats['max_s'] == pytest.approx(3.0, abs=1e-6)


def test_the_summary_reads_the_worst_agent_s_exchange_lag(tmp_path):
    """Per agent from its last /diagnostics; an agent without readable figures is left out."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    from ft_formation.report.bag import agent_timing

    def status(agent, p50, p99, messages='40'):
        values = {'timing.ticks': '10', 'timing.lateness_p50_s': p50,
                  'timing.lateness_p99_s': p99, 'exchange_lag.messages': messages,
                  'exchange_lag.p50_s': p50, 'exchange_lag.p99_s': p99,
                  'exchange_lag.max_s': p99, 'exchange_lag.above_dt': '0'}
        return DiagnosticStatus(hardware_id=f'agent_{agent}', values=[
            KeyValue(key=k, value=v) for k, v in values.items()])

    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                 typestore=get_typestore(Stores.ROS2_JAZZY))
    first = [status(1, '0.5', '0.9'), status(2, '0.002', '0.004')]
    last = [status(1, '0.003', '0.006'), status(2, '0.004', '0.005'),
            status(3, 'nan', 'nan', messages='0'), status(4, '0.1', 'nan')]
    for k, statuses in enumerate((first, last)):
        writer.write(conn, 10**18 + k, serialize_message(DiagnosticArray(status=statuses)))
    writer.close()
    timing = agent_timing(tmp_path / 'bag')
    lag = timing['exchange_lag']
    assert sorted(lag['per_agent']) == [1, 2]           # the last status of each counts
    assert lag['p50_s'] == 0.004 and lag['p99_s'] == 0.006 and lag['max_s'] == 0.006
    assert math.isfinite(lag['per_agent'][1]['messages'])
    # The same statuses carry the tick lateness: agents 3, 4 ('nan') are not read.
    assert sorted(timing['per_agent']) == [1, 2]
    assert timing['lateness_p50_s'] == 0.004 and timing['lateness_p99_s'] == 0.006


def test_an_agent_reports_its_tick_lateness_only_once_it_ran_a_tick():
    """Percentiles of how late the ticks ran; none before the first tick (no 'nan')."""
    from ft_formation.nodes.agent import TickTiming
    timing = TickTiming(0.02)
    assert not any('lateness_p' in key for key in timing.values())
    for k in range(100):
        timing.tick(0.05 if k == 99 else 0.001, 0)
    values = timing.values()
    assert values['timing.late'] == 1 and values['timing.worst_lateness_s'] == 0.05
    assert values['timing.lateness_p50_s'] == 0.001
    assert 0.001 < values['timing.lateness_p99_s'] < 0.05
