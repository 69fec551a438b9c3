#!/usr/bin/env python3
"""
Soak test of a ROS run (issue 13, item 11): ``scripts/soak.py [--duration 600] [...]``.

Runs ``scripts/run_formation.sh`` for ``--duration`` seconds (10 minutes by default; the
CI runs a 60 s version, ``test/test_soak.py``), samples the resident memory of every
process it started every ``--interval`` seconds, and then checks, from the bag and the
samples (``ft_formation/report/soak.py``): per agent, messages published against
recorded (no loss); resident memory of every node at most 10 % above its value after
warm-up; the late-tick share of the second half at most one point above the first's.
Prints the figures, writes ``OUT/soak.json``; exit 0 when every condition holds, 1 when
one fails, 2 when the run itself failed.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parents[1]


def _children() -> dict[int, list[int]]:
    """Return ``{ppid: [pid, ...]}`` of every process in /proc."""
    tree: dict[int, list[int]] = {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            text = stat.read_text()
        except OSError:
            continue
        # The command name is in parentheses and may contain spaces: split after it.
        fields = text[text.rfind(')') + 2:].split()
        tree.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    return tree


def _descendants(root: int) -> list[int]:
    tree, out, todo = _children(), [], [root]
    while todo:
        pid = todo.pop()
        for child in tree.get(pid, []):
            out.append(child)
            todo.append(child)
    return out


def _name(pid: int) -> str | None:
    """Name a node process from its command line, None for anything else."""
    try:
        argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    except OSError:
        return None
    argv = [a.decode(errors='replace') for a in argv if a]
    if '--ros-args' not in argv:
        return None
    exe = Path(argv[argv.index('--ros-args') - 1]).name
    for arg in argv:
        if arg.startswith('agent_id:='):
            return f'agent_{arg.split(":=")[1]}'
        if arg.startswith('agent_ids:='):
            return 'agents_' + arg.split(':=')[1].strip('[]').replace(',', '-')
    return exe


def _rss(pid: int) -> int | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _run_origin(out: Path) -> float:
    """Return the run's start time (epoch s) that the manager wrote to logs/origin.json."""
    return float(json.loads((out / 'logs' / 'origin.json').read_text())['start_time'])


def main(argv=None) -> int:
    """Run the soak test; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--scenario', default=str(REPO / 'params' / 'default.yaml'))
    parser.add_argument('--duration', type=float, default=600.0)
    parser.add_argument('--interval', type=float, default=5.0)
    parser.add_argument('--out', default=str(REPO / 'runs' / 'soak'))
    parser.add_argument('run_args', nargs='*', help='more run_formation.sh options (after --)')
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO))
    from ft_formation.report import soak

    out = Path(args.out)
    cmd = ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', args.scenario,
           '--duration', str(args.duration), '--out', str(out), *args.run_args]
    print('soak:', ' '.join(cmd), flush=True)
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    samples: dict[str, list[tuple[float, int]]] = {}
    t0 = None          # the sampling clock starts when the nodes are up
    while run.poll() is None:
        for pid in _descendants(run.pid):
            name, rss = _name(pid), _rss(pid)
            if name is None or rss is None:
                continue
            if t0 is None:
                t0, t0_wall = time.monotonic(), time.time()
            samples.setdefault(name, []).append((time.monotonic() - t0, rss))
        time.sleep(args.interval)
    log = run.stdout.read()
    if run.returncode != 0:
        print(log[-3000:])
        print(f'soak: the run failed (exit {run.returncode})')
        return 2
    telemetry_every = 1
    if '--telemetry-every' in args.run_args:
        telemetry_every = int(args.run_args[args.run_args.index('--telemetry-every') + 1])
    loss = soak.message_loss(out / 'bag', telemetry_every)
    halves = soak.lateness_halves(out / 'bag')
    # Scenario time 0 on the sampling clock: the origin the topology manager fixed (it
    # waits for the team, so it is not the start delay after the first sample).
    start = _run_origin(out) - t0_wall if t0 is not None else 0.0
    memory = soak.memory_growth(samples, args.duration, start)
    problems = soak.verdict(loss, halves, memory)
    report = {'duration': args.duration, 'loss': loss, 'lateness': halves, 'memory': memory,
              'problems': problems,
              'samples': {k: [[round(t, 2), rss] for t, rss in v] for k, v in samples.items()}}
    (out / 'soak.json').write_text(json.dumps(report, indent=1, default=str) + '\n')
    print(f'soak of {args.duration:g} s: {len(memory)} processes sampled '
          f'{sum(len(v) for v in samples.values())} times')
    for agent, entry in loss.items():
        late = halves.get(agent, {})
        print(f'  agent {agent}: {entry["ticks"]} ticks, output {entry["output"]}, '
              f'telemetry {entry["telemetry"]}; late {late.get("first_half", math.nan):.2%}'
              f' -> {late.get("second_half", math.nan):.2%}')
    for name, entry in memory.items():
        if entry['after_warm_up']:
            print(f'  {name}: rss {entry["after_warm_up"] / 2**20:.1f} -> '
                  f'{entry["end"] / 2**20:.1f} MiB ({entry["growth"]:+.1%})')
    for line in problems:
        print('  FAIL', line)
    print('soak: ' + ('passed' if not problems else f'{len(problems)} problems'))
    return 0 if not problems else 1


if __name__ == '__main__':
    sys.exit(main())
