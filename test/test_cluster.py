"""
Tests of the Dask mapper (``ft_formation.cluster``): the numbers of a single process.

Monte Carlo runs and design sweeps on a local cluster of two workers, and on a scheduler
started here on loopback, give the single-process results to the bit.
"""

import contextlib
import json
import os
from pathlib import Path
import socket
import subprocess
import sys
import time

from ft_formation import cli
from ft_formation.cluster import check_address, open_mapper
from ft_formation.core import montecarlo
from ft_formation.core.errors import ConfigError
from ft_formation.core.scenario import load_scenario
from ft_formation.design import delayed_consensus_hinf as dc
from ft_formation.design import sweep
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

PARAMS = Path(__file__).resolve().parents[1] / 'params'
DEFAULT = PARAMS / 'default.yaml'
SHORT = 2.0          # s of each run: past the first switches, faults at 5 s not needed
SEEDS = [11, 12, 13, 14, 15, 16]


@pytest.fixture(scope='module')
def mapper():
    with open_mapper('local', 2) as handle:
        yield handle


def same_results(a, b) -> bool:
    return (len(a) == len(b) and all(x.record == y.record for x, y in zip(a, b))
            and all(np.array_equal(x.error_norm, y.error_norm, equal_nan=True)
                    for x, y in zip(a, b)))


def test_local_cluster_has_two_workers_and_says_where(mapper):
    assert mapper.workers == 2 and 'local, 2 workers' in mapper.name


def test_batch_runs_on_the_cluster_equal_the_single_process_runs(mapper):
    scenario = load_scenario(DEFAULT)
    alone, how_alone = montecarlo.run_all(scenario, SEEDS, duration=SHORT, workers=1)
    spread, how = montecarlo.run_all(scenario, SEEDS, duration=SHORT, mapper=mapper)
    assert 'batch' in how and 'Dask cluster' in how and 'Dask' not in how_alone
    assert same_results(alone, spread)
    # Companion: a different seed list gives other runs, so equality is not vacuous.
    other, _ = montecarlo.run_all(scenario, [s + 100 for s in SEEDS], duration=SHORT,
                                  mapper=mapper)
    assert not same_results(alone, other)


def test_single_runs_on_the_cluster_equal_the_pool():
    uio = load_scenario(PARAMS / 'default_uio.yaml')       # no batch path: single runs
    with open_mapper('local', 2) as handle:
        spread, how = montecarlo.run_all(uio, [1, 2], duration=0.2, mapper=handle)
    alone, _ = montecarlo.run_all(uio, [1, 2], duration=0.2, workers=1)
    assert 'single runs on a Dask cluster' in how and same_results(alone, spread)


def test_a_failing_task_raises_in_the_caller(mapper):
    with pytest.raises(ZeroDivisionError):
        list(mapper.in_order(divmod, [1, 2], (0,)))
    # the cluster is still usable afterwards
    assert list(mapper.in_order(divmod, [7, 9], (2,))) == [(3, 1), (4, 1)]


# ------------------------------------------------------------------ design sweep
def pair(**kw):
    data = {'A': np.array([[0.0, 1.0], [0.0, 0.0]]), 'B': np.array([[0.0], [1.0]]),
            'C': np.eye(2), 'H': np.array([[1.0, 0.0]]),
            'laplacians': [np.array([[1.0, -1.0], [-1.0, 1.0]])], 'tau_bar': 0.5,
            'mu_bar': 0.0, 'gamma': 10.0}
    data.update(kw)
    return dc.DelayedConsensusProblem(**data)


def rows_without_time(rows):
    return [{k: v for k, v in row.items() if k != 'time_s'} for row in rows]


def test_sweep_on_the_cluster_equals_the_sweep_here(mapper):
    taus = [0.3, 0.9, 1.5]          # points where the first SDP attains the minimum (fast)
    here = sweep.sweep(pair(), 1, taus, montecarlo.PoolMapper(1))
    there = sweep.sweep(pair(), 1, taus, mapper)
    assert rows_without_time(here) == rows_without_time(there)
    assert [row['tau_bar'] for row in here] == taus and all(r['feasible'] for r in here)
    gammas = [row['min_gamma'] for row in here]
    # A longer delay cannot buy a smaller attenuation level (the feasible set shrinks).
    assert all(b >= a * (1 - 1e-6) for a, b in zip(gammas, gammas[1:]))
    assert gammas[-1] > 1.05 * gammas[0]
    # Companion: another problem (a faster delay variation) gives other rows.
    other = sweep.sweep(pair(mu_bar=0.5), 1, taus[:1], mapper)
    assert rows_without_time(other) != rows_without_time(here[:1])


@pytest.mark.parametrize('text, points', [
    ('0.1:0.5:5', [0.1, 0.2, 0.3, 0.4, 0.5]), ('0.3,0.1', [0.3, 0.1]), ('2', [2.0])])
def test_parse_grid(text, points):
    assert np.allclose(sweep.parse_grid(text), points)


@pytest.mark.parametrize('text', ['0.5:0.1:3', '0.1:0.5:1', '0.1:0.5:x', '0:1:3', '-1',
                                  'nan', 'inf', '0.1,0.1', 'a', '', '0.1:0.5:999'])
def test_parse_grid_refuses(text):
    with pytest.raises(ConfigError, match='--sweep-tau'):
        sweep.parse_grid(text)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=30))
def test_parse_grid_fuzz(text):
    try:
        points = sweep.parse_grid(text)
    except ConfigError as err:
        assert '\n' not in str(err)
    else:
        assert 1 <= len(points) <= sweep.MAX_POINTS
        assert all(np.isfinite(points)) and min(points) > 0


# ------------------------------------------------------------------ addresses
@pytest.mark.parametrize('good', ['local', 'tcp://127.0.0.1:8786', 'tls://host.example:1'])
def test_check_address_accepts(good):
    assert check_address(good) == good


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_check_address_fuzz(text):
    try:
        value = check_address(text)
    except ConfigError as err:
        assert '\n' not in str(err) and '--cluster' in str(err)
    else:
        assert value == 'local' or '://' in value


@pytest.mark.parametrize('argv', [
    ['montecarlo', str(DEFAULT), '--runs', '2', '--cluster', 'somewhere'],
    ['design', str(PARAMS / 'default_uio.yaml'), '--sweep-tau', '0.1:0.2:2'],   # a UIO design
    ['design', str(PARAMS / 'design_ring30.yaml'), '--sweep-tau', '0.1:0.1:2'],
    ['design', str(PARAMS / 'design_ring30.yaml'), '--sweep-tau', '0.1,0.2',
     '--cluster', 'nowhere'],
    ['design', str(PARAMS / 'design_ring30.yaml'), '--sweep-tau', '0.1,0.2', '--min-gamma']])
def test_bad_input_one_line_exit_2(argv, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('error:') and '\n' not in err and 'Traceback' not in err


# ------------------------------------------------------------------ a real scheduler
def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def scheduler_with_workers(count: int):
    """Start ``dask scheduler`` and ``count`` one-thread workers on loopback; yield the address."""
    port = free_port()
    address = f'tcp://127.0.0.1:{port}'
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    dask = [sys.executable, '-m', 'distributed.cli.dask_scheduler']
    procs = [subprocess.Popen(dask + ['--host', '127.0.0.1', '--port', str(port),
                                      '--no-dashboard'], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(count):
            procs.append(subprocess.Popen(
                [sys.executable, '-m', 'distributed.cli.dask_worker', address, '--nthreads',
                 '1', '--no-dashboard', '--host', '127.0.0.1'], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(address, timeout=60) as client:      # both up before the command
            client.wait_for_workers(count, timeout=60)
        yield address
    finally:
        for proc in procs:
            proc.terminate()
        deadline = time.monotonic() + 10.0
        for proc in procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()


def test_montecarlo_command_on_a_scheduler_address(tmp_path):
    with scheduler_with_workers(2) as address:
        out = tmp_path / 'remote'
        argv = ['montecarlo', str(DEFAULT), '--runs', '4', '--seed-start', '30',
                '--duration', str(SHORT), '--cluster', address, '--out', str(out)]
        done = subprocess.run([sys.executable, '-m', 'ft_formation.cli'] + argv,
                              capture_output=True, text=True, timeout=240)
        assert done.returncode == 0, done.stderr[-2000:]
        assert f'Dask cluster ({address}, 2 workers)' in done.stdout
    remote = json.loads((out / 'montecarlo.json').read_text())
    scenario = load_scenario(DEFAULT)
    alone, _ = montecarlo.run_all(scenario, [30, 31, 32, 33], duration=SHORT, workers=1)
    assert remote['per_run'] == [json.loads(json.dumps(r.record)) for r in alone]
