"""
Start the package's installed executables from Python (tests, tools).

The Python side of ``scripts/ros_env.sh``. It never imports rclpy, so it can be used
by a test process that must not join a ROS graph itself.

* :func:`resolve_executable` gives the argv prefix that starts an executable the way
  ``ros2 run ft_formation EXE`` would: ``['ros2', 'run', 'ft_formation', EXE]`` where
  ``ros2`` is on PATH, else ``[<prefix>/lib/ft_formation/EXE]`` with ``<prefix>`` the
  package's ament-index prefix (found through ``AMENT_PREFIX_PATH``).
* :class:`ProcessGroup` starts processes, each in its own process group, and stops
  them: SIGINT, then SIGTERM, then SIGKILL, always addressed by pid / process-group id.
* :func:`isolated_ros_env` gives an environment for child processes whose DDS traffic
  stays on this host and in a domain of its own.
"""

import atexit
import os
import shutil
import signal
import subprocess
import time
import weakref

PACKAGE = 'ft_formation'

#: Smallest and largest ROS_DOMAIN_ID handed out by :func:`default_domain_id`.
DOMAIN_ID_MIN = 1
DOMAIN_ID_MAX = 101


def resolve_executable(exe: str) -> list[str]:
    """
    Return the argv prefix that starts executable ``exe`` of ft_formation.

    Parameters
    ----------
    exe : str
        Executable name as installed by setup.py (``agent``, ``ft-formation``, ...).

    Returns
    -------
    list of str
        ``['ros2', 'run', 'ft_formation', exe]`` when ``ros2`` is on PATH, else the
        one-element list ``[<prefix>/lib/ft_formation/<exe>]``.

    Raises
    ------
    FileNotFoundError
        If ``ros2`` is absent and the package or the executable is not installed in
        any prefix of ``AMENT_PREFIX_PATH`` (run ``scripts/setup.sh``).

    """
    if not exe or os.sep in exe:
        raise ValueError(f'not an executable name: {exe!r}')
    if shutil.which('ros2'):
        return ['ros2', 'run', PACKAGE, exe]
    from ament_index_python.packages import get_package_prefix
    from ament_index_python.packages import PackageNotFoundError
    try:
        prefix = get_package_prefix(PACKAGE)
    except (PackageNotFoundError, LookupError, OSError, ValueError) as err:
        raise FileNotFoundError(
            f'package {PACKAGE} not found in AMENT_PREFIX_PATH '
            f'({os.environ.get("AMENT_PREFIX_PATH", "unset")}); '
            'run scripts/setup.sh or source its install') from err
    path = os.path.join(prefix, 'lib', PACKAGE, exe)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise FileNotFoundError(f'no executable {path} (rebuild with scripts/setup.sh)')
    return [path]


def default_domain_id(pid: int | None = None) -> int:
    """
    Return a ROS_DOMAIN_ID derived from a pid, in ``DOMAIN_ID_MIN..DOMAIN_ID_MAX``.

    The id is ``1 + pid % 101``: domain 0 (everybody's default) is never used, and ids
    above 101 are avoided because their DDS ports collide with Linux's ephemeral port
    range. Two concurrent test sessions share a domain only if their pids are equal
    modulo 101; ``FT_FORMATION_ROS_DOMAIN_ID`` overrides the derivation.
    """
    override = os.environ.get('FT_FORMATION_ROS_DOMAIN_ID')
    if override:
        return _check_domain_id(int(override))
    if pid is None:
        pid = os.getpid()
    span = DOMAIN_ID_MAX - DOMAIN_ID_MIN + 1
    return DOMAIN_ID_MIN + pid % span


def _check_domain_id(domain_id: int) -> int:
    if isinstance(domain_id, bool) or not isinstance(domain_id, int):
        raise ValueError(f'ROS_DOMAIN_ID must be an int, got {domain_id!r}')
    if not 0 <= domain_id <= 232:
        raise ValueError(f'ROS_DOMAIN_ID must be in 0..232, got {domain_id}')
    return domain_id


def isolated_ros_env(domain_id: int | None = None) -> dict:
    """
    Return a copy of ``os.environ`` for ROS processes isolated on this host.

    Parameters
    ----------
    domain_id : int, optional
        ROS_DOMAIN_ID to use; by default :func:`default_domain_id` (from this pid).

    Returns
    -------
    dict
        The environment with ``ROS_DOMAIN_ID`` set and
        ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Jazzy's replacement of the
        deprecated ``ROS_LOCALHOST_ONLY``, which is removed from the copy).

    """
    if domain_id is None:
        domain_id = default_domain_id()
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(_check_domain_id(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


_live_groups = weakref.WeakSet()


@atexit.register
def _stop_all_groups():
    for group in list(_live_groups):
        group.stop(timeout=3.0)


class ProcessGroup:
    """
    Processes started together and stopped together.

    Each process runs in a session (and process group) of its own, so a signal sent to
    the group reaches what it started as well (``ros2 run`` starts the node as a child).
    ``stop`` is also run at interpreter exit for groups still alive.

    Examples
    --------
    >>> with ProcessGroup() as group:                       # doctest: +SKIP
    ...     proc = group.start(resolve_executable('agent'), env, 'runs/agent.log')

    """

    def __init__(self):
        self._procs = []
        self._logs = []
        _live_groups.add(self)

    @property
    def processes(self) -> list:
        """Return the ``subprocess.Popen`` objects started, in start order."""
        return list(self._procs)

    def start(self, argv, env=None, log_path=None, cwd=None) -> subprocess.Popen:
        """
        Start ``argv`` in its own process group and return its ``Popen``.

        Parameters
        ----------
        argv : sequence of str
            Command line.
        env : mapping, optional
            Environment (default: inherited).
        log_path : str or path-like, optional
            File receiving stdout and stderr (appended; parent folders are created).
            Without it, output is discarded.
        cwd : str or path-like, optional
            Working directory.

        """
        if log_path is not None:
            folder = os.path.dirname(os.fspath(log_path))
            if folder:
                os.makedirs(folder, exist_ok=True)
            out = open(log_path, 'ab')
            self._logs.append(out)
        else:
            out = subprocess.DEVNULL
        proc = subprocess.Popen(
            [os.fspath(a) for a in argv], env=None if env is None else dict(env),
            cwd=cwd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True)
        self._procs.append(proc)
        return proc

    def stop(self, timeout: float = 10.0) -> dict:
        """
        Stop every process: SIGINT, then SIGTERM, then SIGKILL.

        Parameters
        ----------
        timeout : float
            Seconds to wait after SIGINT; SIGTERM gets half of it (at least 1 s)
            before SIGKILL.

        Returns
        -------
        dict
            pid -> return code, for every process started.

        """
        running = [p for p in self._procs if p.poll() is None]
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, max(timeout / 2, 1.0))):
            if not running:
                break
            for proc in running:
                _signal_group(proc, sig)
            running = _wait_all(running, wait)
        for proc in running:
            _signal_group(proc, signal.SIGKILL)
        _wait_all(running, 5.0)
        # Leftover children of a process that exited (same group): kill them too.
        for proc in self._procs:
            _signal_group(proc, signal.SIGKILL, only_if_group_alive=True)
        for out in self._logs:
            out.close()
        self._logs.clear()
        return {p.pid: p.returncode for p in self._procs}

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.stop()
        return False


def _signal_group(proc, sig, only_if_group_alive=False):
    """Send ``sig`` to the process group led by ``proc`` (its pgid is its pid)."""
    try:
        if only_if_group_alive:
            os.killpg(proc.pid, 0)
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        if not only_if_group_alive and proc.poll() is None:
            try:
                proc.send_signal(sig)
            except ProcessLookupError:
                pass


def _wait_all(procs, timeout):
    """Wait up to ``timeout`` s in total; return the processes still running."""
    deadline = time.monotonic() + timeout
    pending = list(procs)
    while pending:
        pending = [p for p in pending if p.poll() is None]
        if not pending or time.monotonic() >= deadline:
            break
        time.sleep(0.05)
    return pending
