"""
Shared pytest set-up of the ft_formation suite.

* ``ros_env`` (session fixture): the environment for ROS child processes of this
  session, from :func:`ft_formation.launch_util.isolated_ros_env`: a ROS_DOMAIN_ID of
  its own (derived from the pid, 1..101) and DDS discovery limited to localhost.
* markers ``ros`` (needs rclpy / DDS) and ``slow``; ``flake8``, ``pep257`` and
  ``linter`` for the ament linters.
* a default per-test timeout of 300 s when pytest-timeout is installed and no timeout
  is configured (``--timeout``, ``PYTEST_TIMEOUT`` or an ini ``timeout``).
"""

import os

from ft_formation.launch_util import isolated_ros_env
import pytest

DEFAULT_TIMEOUT_S = 300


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
    """Give tests without a timeout marker the default timeout."""
    if not config.pluginmanager.hasplugin('timeout') or _timeout_configured(config):
        return
    for item in items:
        if item.get_closest_marker('timeout') is None:
            item.add_marker(pytest.mark.timeout(DEFAULT_TIMEOUT_S))


@pytest.fixture(scope='session')
def ros_env():
    """Return the environment for this session's ROS processes (isolated domain)."""
    return isolated_ros_env()
