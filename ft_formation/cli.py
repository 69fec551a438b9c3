"""
The ``ft-formation`` command: offline runs, scenario checks, reports, live faults.

Exit codes: 0 success, 1 a run or check that failed, 2 bad input (one line on stderr
naming the file, the key and what is wrong).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

from ft_formation.core.errors import ConfigError


def _load(path: str):
    from ft_formation.core.scenario import load_scenario
    return load_scenario(path)


def _tau(scenario):
    """Return the smallest artificial delay of a sample stamped s (u = 0 for random ones)."""
    model = scenario.link.delay_model()
    return lambda stamp: model.delay(stamp, 0.0)


def cmd_simulate(args) -> int:
    """Run a scenario offline and write summary.json and formation.png."""
    from ft_formation.core.engine import simulate
    from ft_formation.report.summary import format_headline, write_summary
    scenario = _load(args.scenario)
    out = Path(args.out or f'runs/{scenario.name}-offline')
    out.mkdir(parents=True, exist_ok=True)
    last = [0.0]

    def progress(t, total):
        if time.monotonic() - last[0] > 2.0:
            last[0] = time.monotonic()
            print(f'  t = {t:6.1f} / {total:.1f} s', flush=True)

    print(f'simulating {scenario.name!r} offline ({scenario.n_agents} agents, '
          f'{args.duration or scenario.duration} s)', flush=True)
    trace = simulate(scenario, duration=args.duration, progress=progress)
    summary = write_summary(trace, out, tau=_tau(scenario),
                            extra={'scenario': str(Path(args.scenario).resolve())})
    print(format_headline(summary))
    print(f'wrote {out}/summary.json and {out}/formation.png')
    return 0


def cmd_check(args) -> int:
    """Load and validate a scenario, print what was checked."""
    scenario = _load(args.scenario)
    report = {'scenario': scenario.name, 'agents': scenario.n_agents,
              'modes': len(scenario.graphs), 'gains': scenario.controller.gains_source,
              'gain_check': scenario.controller.check,
              'uncertainty': scenario.uncertainty_report,
              'interaction': scenario.interaction_report, 'design': scenario.design}
    print(json.dumps(report, indent=2, default=float))
    return 0


def cmd_info(args) -> int:
    """Print ``name n_agents duration`` of a scenario on one line (for shell scripts)."""
    scenario = _load(args.scenario)
    print(scenario.name, scenario.n_agents, args.duration or scenario.duration)
    return 0


def cmd_show(args) -> int:
    """Print the headline metrics of a summary.json."""
    from ft_formation.report.summary import format_headline
    with open(args.summary, encoding='utf-8') as stream:
        print(format_headline(json.load(stream)))
    return 0


def cmd_report(args) -> int:
    """Build summary.json and formation.png from a recorded bag."""
    from ft_formation.report.bag import trace_from_bag
    from ft_formation.report.summary import format_headline, write_summary
    scenario = _load(args.scenario)
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    trace = trace_from_bag(args.bag, scenario.name, range(1, scenario.n_agents + 1),
                           scenario.model.n, scenario.model.q, scenario.dt, n_ticks)
    out = Path(args.out or Path(args.bag).parent)
    summary = write_summary(trace, out, tau=_tau(scenario))
    print(format_headline(summary))
    return 0


def cmd_reproduce(args) -> int:
    """
    Write an example's report: the paper's figures and claims against our numbers.

    A seed 004 scenario (``controller.type: seed004_*``, named ``seed004_case<k>_*``)
    gets the report of its whole case (``report/seed004.py``: printed, decentralised,
    verified and verified-decentralised runs); there ``--bag`` is ``PATH`` (of the given
    scenario) or ``variant=PATH,...``, ``--search`` runs the solver on the printed LMIs
    and ``--no-verify`` skips the certificate attempt for the printed gains.
    """
    from ft_formation.core.engine import simulate
    from ft_formation.report.seed000 import write_report
    for item in (args.bag.split(',') if args.bag else []):
        path = item.split('=', 1)[-1]
        if not Path(path).exists():
            raise ConfigError('--bag', f'{path}: no such bag', args.scenario)
    scenario = _load(args.scenario)
    from ft_formation.report import seed004
    if seed004.handles(scenario):
        path = seed004.reproduce(args.scenario, out=args.out, bags=args.bag,
                                 duration=args.duration, design=not args.no_design,
                                 solve=args.search, certify=not args.no_verify,
                                 progress=lambda line: print(f'  {line}', flush=True))
        print(f'wrote {path}')
        return 0
    if args.duration:
        import dataclasses
        scenario = dataclasses.replace(scenario, duration=args.duration)
    out = Path(args.out or f'runs/{scenario.name}-report')
    print(f'{scenario.name}: offline run ({scenario.duration} s)', flush=True)
    trace = simulate(scenario)
    ros_trace = None
    if args.bag:
        from ft_formation.report.bag import trace_from_bag
        n_ticks = int(round(scenario.duration / scenario.dt)) + 1
        ros_trace = trace_from_bag(args.bag, scenario.name, range(1, scenario.n_agents + 1),
                                   scenario.model.n, scenario.model.q, scenario.dt, n_ticks)
    command = f'ft-formation reproduce {args.scenario}'
    print('verification runs (zero initial state, worst delay) ...', flush=True)
    path = write_report(scenario, out, trace, command, ros_trace=ros_trace,
                        ros_command=f'scripts/run_formation.sh --scenario {args.scenario}',
                        verify=not args.no_verify, design=not args.no_design,
                        search=args.search, progress=lambda line: print(f'  {line}', flush=True))
    print(f'wrote {path}')
    return 0


def cmd_fault(args) -> int:
    """Publish one live fault command (what ``ros2 topic pub --once`` would do)."""
    import rclpy
    from ft_formation import schemas
    from ft_formation.ros.qos import message_class, qos_for
    rclpy.init()
    node = rclpy.create_node('ft_formation_fault_cli')
    try:
        pub = node.create_publisher(message_class('fault_command'),
                                    schemas.topic('fault_command'), qos_for('fault_command'))
        deadline = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if pub.get_subscription_count() == 0:
            print('error: no fault_injector is listening on '
                  f'{schemas.topic("fault_command")}', file=sys.stderr)
            return 1
        msg = message_class('fault_command')()
        msg.data = ' '.join(args.command)
        pub.publish(msg)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        print(f'sent: {msg.data}')
        return 0
    finally:
        node.destroy_node()
        rclpy.shutdown()


def _design_method(path: str):
    """Return ``design.method`` of a scenario file (None if absent or unreadable)."""
    import yaml
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError):
        return None          # the design's loader reports it with the right key
    design = data.get('design') if isinstance(data, dict) else None
    return design.get('method') if isinstance(design, dict) else None


#: Options of ``ft-formation design`` that only some design methods read.
_DESIGN_OPTIONS = {'theorem': '--theorem', 'min_gamma': '--min-gamma',
                   'max_tau': '--max-tau', 'gamma': '--gamma', 'tau_bar': '--tau-bar'}


def cmd_design(args) -> int:
    """Run the offline design that the scenario's ``design.method`` names (the registry)."""
    from ft_formation.design import registry
    if args.list:
        found = registry.methods()
        width = max(len(method.name) for method in found)
        for method in found:
            former = f' (formerly {", ".join(method.aliases)})' if method.aliases else ''
            print(f'{method.name:<{width}} {method.summary} [{method.paper}]{former}')
        return 0
    if not args.scenario:
        raise ConfigError('design', 'give a SCENARIO (or --list)')
    method = registry.lookup(_design_method(args.scenario), args.scenario)
    stray = [name for name in _DESIGN_OPTIONS
             if getattr(args, name) and name not in method.options]
    if stray:
        owners = sorted({m.family for m in registry.methods() if set(stray) & set(m.options)})
        raise ConfigError('design', f'{", ".join(_DESIGN_OPTIONS[s] for s in stray)}: '
                                    f'{" / ".join(owners)} options, not for {method.name}',
                          args.scenario)
    return method.run(args.scenario, args)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``ft-formation``."""
    parser = argparse.ArgumentParser(prog='ft-formation', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p = sub.add_parser('simulate', help='run a scenario offline')
    p.add_argument('scenario')
    p.add_argument('--out', help='output directory (default runs/<name>-offline)')
    p.add_argument('--duration', type=float, help='override the scenario duration (s)')
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser('check', help='validate a scenario and its gains')
    p.add_argument('scenario')
    p.set_defaults(func=cmd_check)
    p = sub.add_parser('info', help="print 'name n_agents duration' of a scenario")
    p.add_argument('scenario')
    p.add_argument('--duration', type=float)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser('show', help='print the headline metrics of a summary.json')
    p.add_argument('summary')
    p.set_defaults(func=cmd_show)
    p = sub.add_parser('report', help='summary and plot of a recorded bag')
    p.add_argument('bag')
    p.add_argument('--scenario', required=True)
    p.add_argument('--out')
    p.set_defaults(func=cmd_report)
    p = sub.add_parser('reproduce', help='report of a paper example (figures, claims, checks)')
    p.add_argument('scenario')
    p.add_argument('--out', help='output directory (default runs/<name>-report)')
    p.add_argument('--bag', help='bag of the same scenario run over ROS, to compare')
    p.add_argument('--duration', type=float, help='override the scenario duration (s)')
    p.add_argument('--no-verify', action='store_true', help='skip the verification runs')
    p.add_argument('--no-design', action='store_true', help='skip the LMI design section')
    p.add_argument('--search', action='store_true',
                   help='also search the largest tau_bar and smallest gamma (minutes)')
    p.set_defaults(func=cmd_reproduce)
    p = sub.add_parser('fault', help="send a live fault command, e.g. 'agent=2 channel=1 "
                                     "type=loe value=0.5 start=now'")
    p.add_argument('command', nargs='+')
    p.add_argument('--wait', type=float, default=5.0, help='seconds to wait for the injector')
    p.set_defaults(func=cmd_fault)
    p = sub.add_parser('design', help="offline design named by the scenario's design.method "
                                      '(--list: the registered designs)')
    p.add_argument('scenario', nargs='?')
    p.add_argument('--list', action='store_true', help='print the registered designs')
    p.add_argument('--out', help='gains file (default: design.out, else runs/<name>-gains.yaml)')
    p.add_argument('--theorem', type=int, choices=(1, 2, 3))
    p.add_argument('--min-gamma', action='store_true', help='minimise gamma (one SDP)')
    p.add_argument('--max-tau', action='store_true', help='largest tau_bar (bisection)')
    p.add_argument('--gamma', type=float, help='override design.gamma')
    p.add_argument('--tau-bar', type=float, help='override design.tau_bar (s)')
    p.set_defaults(func=cmd_design)
    return parser


def main(argv=None) -> int:
    """Entry point of ``ft-formation``."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    except FileNotFoundError as err:
        what = err.filename or ' '.join(str(a) for a in err.args) or 'a file'
        print(f'error: {what}: file not found', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
