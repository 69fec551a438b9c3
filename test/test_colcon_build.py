"""
colcon build of the package into a temporary workspace, checked through the ament index.

The package is copied into ``<tmp>/src/ft_formation`` (without the venv, workspace and
caches) and built with ``--build-base``/``--install-base`` in ``<tmp>``. Then, with
``AMENT_PREFIX_PATH`` pointing at that install only, ament_index_python must find the
package, every console script must be an executable file where ``ros2 run`` looks
(``<prefix>/lib/ft_formation/<exe>``), and ``share/ft_formation`` must hold the data.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = 'ft_formation'
EXECUTABLES = (
    'agent', 'topology_manager', 'fault_injector', 'reference', 'recorder', 'vehicles',
    'ft-formation')
SHARE_DIRS = ('params', 'msg_schemas', 'scripts')
# Top-level entries of the repository that are not part of the package sources.
TOP_IGNORE = {'.git', '.venv', '.ws', 'build', 'install', 'log', 'runs'}
ANY_IGNORE = ('__pycache__', '*.egg-info', '.pytest_cache', '.hypothesis', '*.pyc')

COLCON_MAIN = 'import sys; from colcon_core.command import main; sys.exit(main())'


def _ignore(directory, names):
    ignored = set(shutil.ignore_patterns(*ANY_IGNORE)(directory, names))
    if Path(directory).resolve() == REPO:
        ignored |= TOP_IGNORE.intersection(names)
    return ignored


@pytest.fixture(scope='module')
def install_prefix(tmp_path_factory):
    """Build the package in a temporary workspace and return its install prefix."""
    pytest.importorskip(
        'colcon_core', reason='colcon is not installed (scripts/setup.sh installs it)')
    ws = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(REPO, ws / 'src' / PACKAGE, ignore=_ignore, symlinks=True)
    env = dict(os.environ)
    env['COLCON_HOME'] = str(ws / 'colcon_home')  # no user defaults or mixins
    cmd = [
        sys.executable, '-c', COLCON_MAIN, '--log-base', str(ws / 'log'), 'build',
        '--base-paths', str(ws / 'src'), '--build-base', str(ws / 'build'),
        '--install-base', str(ws / 'install')]
    result = subprocess.run(
        cmd, cwd=ws, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, timeout=120)
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}'
    return ws / 'install' / PACKAGE


@pytest.fixture
def ament_env(install_prefix, monkeypatch):
    """Point AMENT_PREFIX_PATH at the temporary install only."""
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(install_prefix))
    return install_prefix


def test_package_is_registered(ament_env):
    from ament_index_python.packages import get_package_prefix
    from ament_index_python.packages import get_package_share_directory
    from ament_index_python.packages import get_packages_with_prefixes

    assert PACKAGE in get_packages_with_prefixes()
    assert Path(get_package_prefix(PACKAGE)).resolve() == ament_env.resolve()
    share = Path(get_package_share_directory(PACKAGE))
    assert (share / 'package.xml').is_file()
    for name in SHARE_DIRS:
        assert (share / name).is_dir(), f'share/{PACKAGE}/{name} missing'
    scripts = {p.name for p in (share / 'scripts').iterdir()}
    assert {'setup.sh', 'ros_env.sh', 'requirements.txt'} <= scripts


@pytest.mark.parametrize('exe', EXECUTABLES)
def test_executable_where_ros2_run_looks(ament_env, exe):
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / exe
    assert path.is_file(), f'{path} missing'
    assert os.access(path, os.X_OK), f'{path} not executable'
    shebang = path.read_text().splitlines()[0]
    assert shebang.startswith('#!'), shebang
    interpreter = shebang[2:].strip().split()[0]
    assert os.access(interpreter, os.X_OK), f'{exe}: interpreter {interpreter} missing'


def test_launch_util_resolves_the_install(ament_env, monkeypatch):
    from ft_formation import launch_util

    monkeypatch.setattr(launch_util.shutil, 'which', lambda name: None)
    argv = launch_util.resolve_executable('agent')
    assert argv == [str(Path(ament_env) / 'lib' / PACKAGE / 'agent')]
    with pytest.raises(FileNotFoundError):
        launch_util.resolve_executable('no_such_executable')


def test_package_modules_are_installed(ament_env):
    site = list(ament_env.glob('lib/python3*/site-packages'))
    assert site, 'no site-packages in the install'
    assert (site[0] / PACKAGE / '__init__.py').is_file()
    assert not (site[0] / 'test').exists(), 'the test folder must not be installed'


def test_studies_install_with_their_scenarios(ament_env):
    """
    Every study's scenarios and gains files are installed beside its code.

    Found by a fresh clone's ``reproduce jcse2022``: its ``gains/`` (beside, not under,
    ``scenarios/``) was not installed, and the report said it had no designed gains.
    """
    site = list(ament_env.glob('lib/python3*/site-packages'))[0] / PACKAGE / 'studies'
    source = Path(__file__).resolve().parents[1] / PACKAGE / 'studies'
    wanted = sorted(p.relative_to(source) for p in source.glob('*/**/*.yaml'))
    assert len(wanted) >= 9 and Path('jcse2022/gains/from_scratch.yaml') in wanted
    missing = [str(p) for p in wanted if not (site / p).is_file()]
    assert not missing, missing
