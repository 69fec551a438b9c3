#!/usr/bin/env python3
"""
Scale benchmark (issue 12): N agents over ROS at R Hz against bare rclpy, on this machine.

``python scripts/bench_scale.py [--sizes 6,12,30] [--rates 50,100] [--duration 20]``

For each N x R it generates a ring scenario (two modes: the ring and the ring with
chords, constant delay 0.05 s, 5 % loss, no faults), runs it through
``scripts/run_formation.sh`` (agents split per process as the script chooses, or
``--agents-per-process K``) and reads back what the run says about itself: the lag of
the neighbour exchange (p50 / p99 of the worst agent: receive time minus the stamp of
the neighbour outputs it received, ``exchange_lag`` on ``/diagnostics``), the recorder's
lag of agent telemetry beside it, the share of late ticks, whether the run
kept real time, the CPU the run's processes used (in cores, over the run's wall time)
and its parity with the offline engine on the same scenario: per-agent formation RMS
(the ROS tests' rule, within 10 % + 0.02 of the offline run), link loss rate and
expired fraction side by side. The baseline in the same run is bare rclpy: the same N
nodes publishing a JointState at R Hz to their two ring neighbours, in as many
processes, measuring receive time minus stamp at the same hop (neighbour to neighbour,
the worst node's p50 / p99). It is the easier case: its stamp is the time of sending,
while an agent's stamp is its tick's due time, so the agent's lag also holds how late the
tick ran and the step before the publication; and it leaves out its first 10 %.

A timing benchmark: run it alone on the machine. It prints one line per case and writes
``runs/bench_scale/results.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]

BARE = r"""
import json, sys, time
import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
ids, n = json.loads(sys.argv[1]), int(sys.argv[2])
rate, duration = float(sys.argv[3]), float(sys.argv[4])
rclpy.init()
lags, missed, nodes = {i: [] for i in ids}, [0], []
start = time.time() + 3.0
for i in ids:
    node = Node(f'bare_{i}')
    pub = node.create_publisher(JointState, f'/bare_{i}/out', 50)
    for j in ((i - 2) % n + 1, i % n + 1):
        node.create_subscription(JointState, f'/bare_{j}/out', lambda m, i=i: lags[i].append(
            time.time() - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)), 50)
    state = {'k': 0}
    def tick(pub=pub, state=state):
        now = time.time()
        if now < start:
            return
        due = start + state['k'] / rate
        if now - due > 1.0 / rate:
            missed[0] += 1
        state['k'] += 1
        msg = JointState()
        msg.header.stamp.sec = int(now); msg.header.stamp.nanosec = int((now % 1) * 1e9)
        msg.name = [f'x.{k}' for k in range(4)]; msg.position = [0.0] * 4
        pub.publish(msg)
    node.create_timer(1.0 / rate, tick)
    nodes.append(node)
from rclpy.executors import SingleThreadedExecutor
ex = SingleThreadedExecutor()
for node in nodes:
    ex.add_node(node)
while time.time() < start + duration:
    ex.spin_once(timeout_sec=0.01)
per_node = [np.array(v[len(v) // 10:]) for v in lags.values() if v]
p = [np.percentile(a, (50, 99)) for a in per_node] or [(np.nan, np.nan)]
print(json.dumps({'p50': float(max(q[0] for q in p)), 'p99': float(max(q[1] for q in p)),
                  'missed': missed[0], 'ticks': int(len(ids) * duration * rate)}))
"""


def ring_scenario(n: int, rate: float, duration: float) -> dict:
    """Return the benchmark scenario for ``n`` planar agents on a ring at ``rate`` Hz."""
    import yaml
    base = yaml.safe_load((REPO / 'params' / 'default.yaml').read_text())
    # [i, j]: agent i receives from j; the ring i <- i - 1, chords across every third.
    ring = [[i, (i - 2) % n + 1] for i in range(1, n + 1)]
    chords = ring + [[i, (i + n // 2 - 1) % n + 1] for i in range(1, n + 1, 3)]
    angle = [2 * math.pi * i / n for i in range(n)]
    base.update(
        name=f'scale_{n}x{int(rate)}', duration=duration, rate=rate, seed=3,
        graphs={'modes': [{'name': 'ring', 'edges': ring},
                          {'name': 'ring_chords', 'edges': chords}]},
        switching={'law': 'sojourn_rates', 'initial_mode': 1,
                   'rates_low': [[0.0, 0.2], [0.3, 0.0]],
                   'rates_high': [[0.0, 0.6], [0.9, 0.0]], 'h_ref': 2.0,
                   'interpolation': 'ramp'},
        links={'delay': {'type': 'constant', 'value': 0.05},
               'loss': {'type': 'bernoulli', 'p': 0.05}, 'max_age': 1.0},
        faults=[])
    base['agents']['count'] = n
    base['agents']['initial_states'] = [[4 * math.cos(a) + 0.5, 0.0, 4 * math.sin(a), 0.0]
                                        for a in angle]
    base['formation']['variables'] = {'phi': f'(i - 1)*2*pi/{n}'}
    return base


def run_ros(path: Path, out: Path, split: str | None, env=None) -> dict:
    """Run one scenario over ROS and return its figures."""
    cmd = ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(path),
           '--out', str(out)]
    if split:
        cmd += ['--agents-per-process', split]
    before = _children_cpu()
    started = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    wall = time.monotonic() - started
    cpu = _children_cpu() - before
    if proc.returncode != 0:
        return {'error': proc.stdout[-500:] + proc.stderr[-500:]}
    summary = json.loads((out / 'summary.json').read_text())
    lag = summary['timing']['exchange_lag']
    recorded = summary['recorder']['lag']['telemetry']
    links = summary['links']
    return {'lag_p50': lag['p50_s'], 'lag_p99': lag['p99_s'],
            'recorder_lag_p50': recorded['p50_s'], 'recorder_lag_p99': recorded['p99_s'],
            'late': summary['timing']['late_fraction'],
            'tick_lateness_p50': summary['timing'].get('lateness_p50_s'),
            'tick_lateness_p99': summary['timing'].get('lateness_p99_s'),
            'kept_real_time': not summary['timing']['fell_behind'],
            'loss_rate': links['loss_rate'],
            'expired_fraction': links.get('expired_fraction'),
            'stale_fraction': links['stale_fraction'],
            'cpu_cores': cpu / wall, 'wall_s': wall,
            'rms': summary['formation_error']['full']['per_agent'],
            'per_process': proc.stdout.split('(', 1)[1].split(' per process')[0]
            if ' per process' in proc.stdout else None}


def _children_cpu() -> float:
    """Return the user + system CPU seconds of the waited-for child processes so far."""
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_offline(path: Path) -> dict:
    """Run the same scenario offline; return the figures the ROS run is compared with."""
    from ft_formation.core import metrics
    from ft_formation.core.engine import simulate
    from ft_formation.core.scenario import load_scenario
    scenario = load_scenario(path)
    summary = metrics.summarize(simulate(scenario), **metrics.link_bounds(scenario))
    return {'rms': summary['formation_error']['full']['per_agent'],
            'loss_rate': summary['links']['loss_rate'],
            'expired_fraction': summary['links'].get('expired_fraction')}


def parity(ros: dict, off: dict) -> bool:
    """Return True when every agent's RMS is within 10 % + 0.02 of the offline one."""
    from ft_formation.report.parity import within_rule
    return within_rule(ros['rms'], off['rms'])


def run_bare(n: int, rate: float, duration: float, processes: int, env=None) -> dict:
    """Run the bare-rclpy baseline with ``n`` nodes in ``processes`` processes."""
    groups = [list(range(1 + k, n + 1, processes)) for k in range(processes)]
    procs = [subprocess.Popen([sys.executable, '-c', BARE, json.dumps(g), str(n), str(rate),
                               str(duration)], stdout=subprocess.PIPE, text=True, env=env)
             for g in groups if g]
    results = [json.loads(p.communicate(timeout=duration + 120)[0].strip().splitlines()[-1])
               for p in procs]
    ticks = sum(r['ticks'] for r in results)
    return {'lag_p50': max(r['p50'] for r in results),
            'lag_p99': max(r['p99'] for r in results),
            'late': sum(r['missed'] for r in results) / ticks if ticks else None}


def _ms(value) -> str:
    return 'n/a' if value is None else f'{value * 1e3:.1f} ms'


def _fraction(value) -> str:
    return 'n/a' if value is None else f'{value:.3f}'


def main(argv=None) -> int:
    """Run the benchmark; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--sizes', default='6,12,30')
    parser.add_argument('--rates', default='50,100')
    parser.add_argument('--duration', type=float, default=20.0)
    parser.add_argument('--agents-per-process', default=None)
    parser.add_argument('--out', default=str(REPO / 'runs' / 'bench_scale'))
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO))
    import yaml
    from ft_formation.launch_util import isolated_ros_env
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = isolated_ros_env()
    results = []
    for n in (int(v) for v in args.sizes.split(',')):
        for rate in (float(v) for v in args.rates.split(',')):
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / f'scale_{n}.yaml'
                path.write_text(yaml.safe_dump(ring_scenario(n, rate, args.duration)))
                ros = run_ros(path, out / f'{n}x{int(rate)}', args.agents_per_process, env)
                off = run_offline(path)
            processes = int(math.ceil(n / int(ros.get('per_process') or 1)))
            bare = run_bare(n, rate, args.duration, processes, env)
            row = {'n': n, 'rate': rate, 'processes': processes, 'ros': ros, 'bare': bare,
                   'offline': off}
            results.append(row)
            if 'error' in ros:
                print(f'{n:3d} x {rate:5.0f} Hz: the run failed: {ros["error"][-200:]}')
                continue
            row['parity'] = parity(ros, off)
            # The target is the 30 x 100 Hz row; every row is held to the same rule.
            target = (ros['lag_p99'] <= 2 * bare['lag_p99'] and ros['late'] <= 0.01
                      and row['parity'])
            print(f'{n:3d} x {rate:5.0f} Hz in {processes:2d} processes: ft_formation '
                  f'exchange lag p50 {ros["lag_p50"] * 1e3:7.1f} ms p99 '
                  f'{ros["lag_p99"] * 1e3:7.1f} ms (recorder p99 '
                  f'{ros["recorder_lag_p99"] * 1e3:.1f} ms; worst tick lateness p50 '
                  f'{_ms(ros["tick_lateness_p50"])} p99 {_ms(ros["tick_lateness_p99"])}), '
                  f'late {ros["late"]:.1%}, real time '
                  f'{"kept" if ros["kept_real_time"] else "LOST"}, CPU '
                  f'{ros["cpu_cores"]:.2f} cores; bare rclpy p50 '
                  f'{bare["lag_p50"] * 1e3:6.1f} ms p99 {bare["lag_p99"] * 1e3:6.1f} ms, '
                  f'late {bare["late"]:.1%}; loss ROS {ros["loss_rate"]:.3f} offline '
                  f'{off["loss_rate"]:.3f}, expired ROS {_fraction(ros["expired_fraction"])} '
                  f'offline {_fraction(off["expired_fraction"])}; RMS parity '
                  f'{"yes" if row["parity"] else "NO"}; rule (p99 <= 2 x bare, <= 1 % late, '
                  f'parity) {"met" if target else "NOT met"}'
                  f'{" <- the target row" if (n, rate) == (30, 100.0) else ""}',
                  flush=True)
    (out / 'results.json').write_text(json.dumps(results, indent=1) + '\n')
    print(f'wrote {out / "results.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
