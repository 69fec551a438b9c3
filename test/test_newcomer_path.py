"""
README's newcomer path: ``source scripts/setup.sh``, then ``ft-formation`` works.

The shell starts from an environment with every trace of an earlier set-up of this
checkout removed (its ``.venv`` and ``.ws`` entries in PATH and the ament / Python
paths, ``VIRTUAL_ENV`` and the ``FT_*`` exports), as a new terminal would.
"""

import os
from pathlib import Path
import subprocess

REPO = Path(__file__).resolve().parents[1]
OURS = (str(REPO / '.venv'), str(REPO / '.ws'))
PATH_LISTS = ('PATH', 'AMENT_PREFIX_PATH', 'PYTHONPATH', 'CMAKE_PREFIX_PATH',
              'COLCON_PREFIX_PATH', 'LD_LIBRARY_PATH')
EXPORTS = ('VIRTUAL_ENV', 'FT_FORMATION_ROS', 'FT_REPO', 'FT_VENV', 'FT_WS')


def _fresh_env():
    """Return os.environ without this checkout's set-up."""
    env = dict(os.environ)
    for name in EXPORTS:
        env.pop(name, None)
    for name in PATH_LISTS:
        if name in env:
            kept = [p for p in env[name].split(os.pathsep)
                    if p and not p.startswith(OURS)]
            env[name] = os.pathsep.join(kept)
    return env


def test_ft_formation_is_on_path_after_sourcing_setup():
    """``source scripts/setup.sh`` puts ft-formation on PATH; --help exits 0."""
    script = ('source scripts/setup.sh >/dev/null 2>&1 && command -v ft-formation '
              '&& ft-formation --help && echo "recorder: $(command -v recorder)"')
    proc = subprocess.run(['bash', '-c', script], cwd=REPO, env=_fresh_env(),
                          capture_output=True, text=True, timeout=280)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == str(REPO / '.venv' / 'bin' / 'ft-formation')
    assert 'usage: ft-formation' in proc.stdout
    for command in ('simulate', 'check', 'reproduce', 'design'):
        assert command in proc.stdout
    # Only ft-formation: the nodes' generic names stay off PATH (`ros2 run` starts them).
    assert not lines[-1].startswith(f'recorder: {REPO}'), lines[-1]
