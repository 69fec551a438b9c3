"""The parity helpers of the integration tests (test/parity.py), offline."""

import json

from ft_formation.report import bag
import numpy as np
from parity import assert_rms_parity, require_real_time
import pytest


def _timing(late: int, ticks=(101, 101)) -> dict:
    per_agent = {i + 1: {'ticks': float(n), 'late': float(late), 'worst_lateness_s': 0.3,
                         'burst_max': 12.0} for i, n in enumerate(ticks)}
    total = float(sum(ticks))
    return {'per_agent': per_agent, 'ticks': total, 'late_fraction': 2 * late / total,
            'worst_lateness_s': 0.3, 'burst_max': 12.0,
            'fell_behind': 2 * late / total > bag.LATE_SHARE_LIMIT}


def _run(tmp_path, missing=()):
    (tmp_path / 'summary.json').write_text(json.dumps(
        {'recorder': {'last_tick_missing': list(missing)}}))
    return tmp_path


def test_a_run_in_real_time_passes(monkeypatch, tmp_path):
    monkeypatch.setattr(bag, 'agent_timing', lambda path: _timing(late=0, ticks=(101, 95)))
    assert require_real_time(_run(tmp_path), 2, 101)['fell_behind'] is False


def test_a_run_that_fell_behind_skips_with_its_figures(monkeypatch, tmp_path):
    monkeypatch.setattr(bag, 'agent_timing', lambda path: _timing(late=30))
    with pytest.raises(pytest.skip.Exception, match=r'29\.7% of the ticks ran late'):
        require_real_time(_run(tmp_path), 2, 101)


def test_a_missing_agent_or_last_tick_fails_even_when_slow(monkeypatch, tmp_path):
    monkeypatch.setattr(bag, 'agent_timing', lambda path: _timing(late=30))
    with pytest.raises(AssertionError):
        require_real_time(_run(tmp_path), 3, 101)   # an agent did not report
    with pytest.raises(AssertionError):
        require_real_time(_run(tmp_path, missing=[2]), 2, 101)   # its last tick is missing
    monkeypatch.setattr(bag, 'agent_timing', lambda path: _timing(late=0, ticks=(101, 102)))
    with pytest.raises(AssertionError):
        require_real_time(_run(tmp_path), 2, 101)   # more ticks than the run has


def test_the_rms_rule_holds_within_ten_percent_and_fails_beyond():
    window = np.ones(10, dtype=bool)
    off = np.ones((2, 10, 1))
    assert_rms_parity(off * 1.1, off, window)
    with pytest.raises(AssertionError):
        assert_rms_parity(off * 1.15, off, window)
    with pytest.raises(AssertionError):
        assert_rms_parity(off * 0.85, off, window)


def test_missing_or_non_finite_values_fail_the_rule():
    from ft_formation.report.parity import within_rule
    assert within_rule([1.0, 2.0], [1.0, 2.0])
    assert not within_rule([], [])
    assert not within_rule([1.0], [1.0, 2.0])
    assert not within_rule([None, 2.0], [1.0, 2.0])
    assert not within_rule([np.nan, 2.0], [1.0, 2.0])
    assert not within_rule([1.0, 2.0], [1.0, np.inf])


def test_same_samples_share_counts_the_uses_made_alike():
    """Offline uses stamps 0..8 at ticks 1..9; ROS one newer at 2 ticks, none at 1."""
    from types import SimpleNamespace
    from ft_formation.report.parity import same_samples_share
    offline = np.r_[np.nan, np.arange(9) * 0.01]
    ros = offline.copy()
    ros[3] = 0.03               # the same-tick sample: not the engine's
    ros[5] = 0.05
    ros[7] = np.nan             # nothing used
    off = SimpleNamespace(used_stamp=[None, {1: offline}])
    assert same_samples_share(SimpleNamespace(used_stamp=[None, {1: offline}]), off) == 1.0
    assert same_samples_share(SimpleNamespace(used_stamp=[None, {1: ros}]), off) == 6 / 9
    assert same_samples_share(SimpleNamespace(used_stamp=[None, {}]), off) == 0.0
    assert same_samples_share(off, SimpleNamespace(used_stamp=[None, {}])) is None
