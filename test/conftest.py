"""
Shared pytest set-up of the ft_formation suite.

* ``ros_env`` (session fixture): the environment for ROS child processes of this
  session, from :func:`ft_formation.launch_util.isolated_ros_env`: a ROS_DOMAIN_ID of
  its own (derived from the pid, 1..101) and DDS discovery limited to localhost.
* markers ``ros`` (needs rclpy / DDS) and ``slow``; ``flake8``, ``pep257`` and
  ``linter`` for the ament linters.
* a default per-test timeout of 300 s when pytest-timeout is installed and no timeout
  is configured (``--timeout``, ``PYTEST_TIMEOUT`` or an ini ``timeout``).
* the longest files first (``LONGEST_FIRST``): the offline phase hands files to its two
  workers in collection order (``--dist loadfile``), and a long file handed out last
  runs on alone at the end (the golden check took 307 s in a 15 min phase).
"""

import os

from ft_formation.launch_util import isolated_ros_env
import pytest

DEFAULT_TIMEOUT_S = 300
#: Test files by their duration in the suite, longest first (s: one run on a slow day).
LONGEST_FIRST = (
    'test_golden.py',                              # 307
    'test_report_jcse2022.py',                     # 150
    'test_report_seed004.py',                      # 105
    'test_fuzz_inputs.py',                         # 104
    'test_design_output_coupled_verified.py',      # 84
    'test_reindex.py',                             # 76
    'test_delay_ftc.py',                           # 74
    'test_lqr_consensus.py',                       # 69
    'test_li2025.py',                              # 56
    'test_flake8.py',                              # 44
)


def pytest_configure(config):
    """Register the suite's markers."""
    for line in (
            'ros: needs rclpy and a working DDS (ROS 2 processes talking)',
            'slow: takes more than a few seconds',
            'flake8: runs ament_flake8',
            'pep257: runs ament_pep257',
            'linter: a code linter'):
        config.addinivalue_line('markers', line)


def _timeout_configured(config):
    if config.getoption('timeout', default=None) is not None:
        return True
    if os.environ.get('PYTEST_TIMEOUT'):
        return True
    try:
        return bool(config.getini('timeout'))
    except ValueError:
        return False


def pytest_collection_modifyitems(config, items):
    """Put the longest files first; give tests without a timeout marker the default one."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))    # stable sort
    if not config.pluginmanager.hasplugin('timeout') or _timeout_configured(config):
        return
    for item in items:
        if item.get_closest_marker('timeout') is None:
            item.add_marker(pytest.mark.timeout(DEFAULT_TIMEOUT_S))


@pytest.fixture(scope='session')
def ros_env():
    """Return the environment for this session's ROS processes (isolated domain)."""
    return isolated_ros_env()
