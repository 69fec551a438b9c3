"""
One place decides a run's horizon (``core.engine.with_duration``; issue 13, item 2).

A run longer than its scenario file (``simulate --duration``, ``-p duration:=``) used to
keep the switching path drawn for the file's duration: the topology froze after it.
"""

import dataclasses
from pathlib import Path

from ft_formation.core.engine import simulate, switching_path, with_duration
from ft_formation.core.errors import ConfigError
from ft_formation.core.scenario import load_scenario, scenario_from_dict
import pytest
import yaml

DEFAULT = Path(__file__).resolve().parents[1] / 'params' / 'default.yaml'


@pytest.fixture(scope='module')
def short():
    return dataclasses.replace(load_scenario(DEFAULT), duration=4.0)


def test_a_longer_run_switches_all_along(short):
    trace = simulate(with_duration(short, 30.0), duration=None)
    assert trace.t[-1] == pytest.approx(30.0)
    late = [t for t, _ in trace.switches if t > 5.0]
    assert len(late) >= 5, trace.switches          # the old path ended at 5 s
    # The same path as a scenario whose file says 30 s.
    direct = switching_path(dataclasses.replace(short, duration=30.0))
    assert [(float(t), int(m) + 1) for t, m in zip(direct.times, direct.modes)
            if t <= 30.0] == trace.switches


def test_simulate_with_a_duration_is_with_duration(short):
    a = simulate(short, duration=12.0)
    b = simulate(with_duration(short, 12.0))
    assert a.switches == b.switches and (a.x == b.x).all()


def test_a_shorter_run_keeps_the_prefix(short):
    full = switching_path(dataclasses.replace(short, duration=30.0))
    part = switching_path(with_duration(dataclasses.replace(short, duration=30.0), 10.0))
    n = sum(1 for t in part.times if t <= 10.0)
    assert list(part.times[:n]) == list(full.times[:n])


def test_a_longer_horizon_is_checked_like_the_file(tmp_path):
    """A delay that leaves its bound only after the file's duration is refused then."""
    data = yaml.safe_load(DEFAULT.read_text())
    data['duration'] = 20.0
    data['links']['delay'] = {'type': 'function', 'expr': '0.01*t', 'max': 0.3}
    scenario = scenario_from_dict(data, str(tmp_path / 'grow.yaml'))
    assert with_duration(scenario, 25.0).duration == 25.0
    with pytest.raises(ConfigError, match='links.delay'):
        with_duration(scenario, 40.0)


def test_a_reactivated_link_holds_a_fresh_sample():
    """
    Links carry samples in every mode (issue 13, item 1).

    Without loss every sample in use is at most tau_bar + dt old, across mode switches;
    the old link model held the last sample of an inactive link (up to max_age, 2 s).
    With loss the only stale use left is holding after a loss, and the loss rate is the
    scenario's p within its binomial band.
    """
    import math
    from ft_formation.core import metrics
    scenario = load_scenario(DEFAULT)
    data = yaml.safe_load(DEFAULT.read_text())
    data['links']['loss'] = {'type': 'none'}
    lossless = scenario_from_dict(data, str(DEFAULT))
    bounds = metrics.link_bounds(lossless)
    head = metrics.summarize(simulate(lossless, duration=20.0), **bounds)['headline']
    assert head['switches'] >= 10
    assert head['stale_fraction'] == 0.0 and head['delay_ok'] is True
    assert head['loss_rate'] == 0.0
    summary = metrics.summarize(simulate(scenario, duration=20.0), **bounds)
    head, links = summary['headline'], summary['links']
    p = scenario.link.loss['p']
    assert abs(links['loss_rate'] - p) < 4 * math.sqrt(p * (1 - p) / links['sent'])
    assert 0.0 < head['stale_fraction'] < 2 * p and head['delay_ok'] is True
