"""
Independent tasks on a Dask distributed cluster: Monte Carlo runs and design sweeps.

``ft-formation montecarlo ... --cluster ADDRESS`` and ``ft-formation design ...
--sweep-tau ... --cluster ADDRESS`` hand their tasks (chunks of runs, points of a
grid) to a :class:`DaskMapper` instead of this machine's process pool
(:class:`ft_formation.core.montecarlo.PoolMapper`). ``ADDRESS`` is ``local`` (a
``LocalCluster`` of worker processes on this machine, ``--workers`` of them) or a running
scheduler's address (``tcp://host:8786``: start ``dask scheduler`` on one machine and
``OPENBLAS_NUM_THREADS=1 dask worker tcp://host:8786 --nthreads 1`` on each, with
ft_formation importable there).

Why Dask distributed and not Ray: the tasks are few and coarse (a chunk of 64 runs, one
SDP), independent, and need no shared state beyond one scenario sent once; Dask's
pure-Python wheels install beside numpy 1.26 and 2.x on Python 3.11 and 3.12, its local
cluster is a few ordinary processes, and a real cluster is two commands. Ray would add
a large native runtime (object store, raylets) for nothing these tasks use.

The results are those of the single-process run to the bit: a task is the same
function on the same arguments (the chunking depends only on the number of workers,
:func:`ft_formation.core.montecarlo.chunk_parts`), and each worker runs one task at a
time with one BLAS thread.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re

from ft_formation.core.errors import ConfigError

__all__ = ['DaskMapper', 'open_mapper', 'check_address', 'check_options', 'LOCAL']

#: ``--cluster`` value of a cluster started on this machine for the command.
LOCAL = 'local'
_ADDRESS = re.compile(r'^(tcp|tls|ucx|inproc)://[^\s/]+$')
#: Seconds to reach a scheduler or to wait for its first worker.
CONNECT_TIMEOUT = 30.0


def check_address(text) -> str:
    """
    Return ``text`` if it is ``local`` or a scheduler address ``scheme://host:port``.

    Raises
    ------
    ConfigError
        One line naming ``--cluster`` otherwise.

    """
    value = str(text).strip()
    if value != LOCAL and not _ADDRESS.match(value):
        raise ConfigError('--cluster', "expected 'local' or a scheduler address such as "
                                       f'tcp://host:8786, got {str(text)!r}')
    return value


def check_options(cluster, workers) -> None:
    """
    Check the ``--cluster`` / ``--workers`` pair of a command that maps tasks.

    Raises
    ------
    ConfigError
        One line naming the option: ``--workers`` below 1, or ``--cluster`` not an
        address (:func:`check_address`). None means not given.

    """
    if workers is not None and workers < 1:
        raise ConfigError('--workers', f'must be >= 1, got {workers}')
    if cluster is not None:
        check_address(cluster)


class DaskMapper:
    """
    Map a task over items on a Dask cluster, results in the order of the items.

    The mapper protocol of :class:`ft_formation.core.montecarlo.PoolMapper`:
    ``workers`` and ``in_order(fn, items, shared)``. ``shared`` (the scenario, the batch plan,
    the design problem) is sent once to every worker (``scatter(broadcast=True)``), not
    once per task.

    Parameters
    ----------
    client : distributed.Client
        A connected client.
    name : str
        Where the run says it ran (``Dask cluster (local, 2 workers)``).

    """

    def __init__(self, client, name: str):
        self.client = client
        self.workers = max(1, len(client.scheduler_info().get('workers', {})))
        self.name = name

    def in_order(self, fn, items, shared: tuple = ()):
        """Yield ``fn(item, *shared)`` for every item, in order; a task's error re-raises."""
        futures = []
        try:
            handles = [self.client.scatter(obj, broadcast=True, hash=False) for obj in shared]
            futures = [self.client.submit(fn, item, *handles, pure=False) for item in items]
            for future in futures:
                yield future.result()
        except (OSError, TimeoutError) as exc:      # the cluster, not the task, failed
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError('--cluster', f'lost the cluster ({self.name}): {first}') from None
        finally:
            self.client.cancel(futures)


@contextlib.contextmanager
def open_mapper(address: str, workers: int | None = None):
    """
    Yield a :class:`DaskMapper` on a local cluster or on the scheduler at ``address``.

    Parameters
    ----------
    address : str
        ``local`` or a scheduler address (:func:`check_address`).
    workers : int, optional
        Worker processes of a local cluster (default: the cores), one thread each;
        not used with a scheduler address (its workers are the cluster's).

    Raises
    ------
    ConfigError
        One line when the scheduler cannot be reached or has no worker.

    """
    address = check_address(address)
    # Workers inherit the environment: one BLAS thread each, as in the command itself.
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    from distributed import Client, LocalCluster
    with contextlib.ExitStack() as stack:
        if address == LOCAL:
            from ft_formation.core.montecarlo import default_workers
            count = default_workers() if workers is None else max(1, int(workers))
            cluster = stack.enter_context(LocalCluster(
                n_workers=count, threads_per_worker=1, processes=True,
                dashboard_address='127.0.0.1:0', silence_logs=logging.WARNING))
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT))
                client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as exc:
                raise ConfigError('--cluster', f'no scheduler with a worker at {address} '
                                               f'within {CONNECT_TIMEOUT:g} s: {exc}') from None
        mapper = DaskMapper(client, '')
        mapper.name = f'Dask cluster ({address}, {mapper.workers} workers)'
        yield mapper
