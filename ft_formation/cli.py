"""
The ``ft-formation`` command: offline runs, scenario checks, reports, live faults.

Exit codes: 0 success, 1 a run or check that failed, 2 bad input (one line on stderr
naming the file, the key and what is wrong).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
import sys
import time

from ft_formation.core.errors import ConfigError


def _load(path: str):
    from ft_formation.core.scenario import load_scenario
    return load_scenario(path)


def _settle_band(args) -> None:
    """Refuse a settling band that is not a finite number > 0 (one line, exit 2)."""
    band = getattr(args, 'settle_band', None)
    if band is not None and not (band > 0.0 and band != float('inf')):
        raise ConfigError('--settle-band', f'must be a finite number > 0, got {band}')


def _one_blas_thread() -> None:
    """
    Give this process (and the workers it starts) one BLAS thread, if numpy is not loaded.

    The batch's small products spin idle threads on a shared machine (a 8x8 expm took
    16 ms instead of 0.03 ms with the default threads), and a sweep's points must run
    with the same BLAS in the pool as on a cluster's workers to give the same numbers.
    """
    if 'numpy' not in sys.modules:
        os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')


def cmd_simulate(args) -> int:
    """Run a scenario offline and write summary.json and formation.png."""
    from ft_formation.core.engine import simulate
    from ft_formation.core.metrics import link_bounds
    from ft_formation.core.montecarlo import parse_seed
    from ft_formation.report.summary import format_headline, write_summary
    _settle_band(args)
    seed = None if args.seed is None else parse_seed(args.seed)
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
    trace = simulate(scenario, duration=args.duration, progress=progress, seed=seed)
    summary = write_summary(trace, out, **link_bounds(scenario), settle_band=args.settle_band,
                            extra={'scenario': str(Path(args.scenario).resolve())})
    print(format_headline(summary))
    print(f'wrote {out}/summary.json and {out}/formation.png')
    return 0


def cmd_montecarlo(args) -> int:
    """Run a scenario over K seeds; write montecarlo.json, bands.npz, montecarlo.png."""
    _one_blas_thread()
    from ft_formation.core import montecarlo
    from ft_formation.core.engine import with_duration
    from ft_formation.report.montecarlo import ProgressBar, write_outputs
    import numpy as np
    if args.duration is not None and not 0.0 < args.duration < float('inf'):
        raise ConfigError('--duration', f'must be a finite number > 0, got {args.duration}')
    from ft_formation.cluster import check_options
    check_options(args.cluster, args.workers)
    montecarlo.seed_list(args.runs, args.seeds, args.seed_start)   # bad ones before the load
    scenario = _load(args.scenario)
    seeds = montecarlo.seed_list(args.runs, args.seeds, args.seed_start, scenario.seed)
    scenario = with_duration(scenario, args.duration)
    out = Path(args.out or f'runs/{scenario.name}-montecarlo')
    started = time.perf_counter()
    print(f'monte carlo of {scenario.name!r}: {len(seeds)} runs of {scenario.duration:g} s, '
          f'seeds {seeds[0]}..{seeds[-1]}', flush=True)
    with contextlib.ExitStack() as stack:
        mapper = None
        if args.cluster is not None:
            print(f'  starting / joining the Dask cluster {args.cluster}', flush=True)
            from ft_formation.cluster import open_mapper
            mapper = stack.enter_context(open_mapper(args.cluster, args.workers))
        bar = ProgressBar(len(seeds))
        results, how = montecarlo.run_all(scenario, seeds, workers=args.workers, progress=bar,
                                          mapper=mapper)
        bar.close()
    print(f'  computed by {how}', flush=True)
    wall = time.perf_counter() - started
    t = np.arange(results[0].error_norm.size) * scenario.dt
    summary = write_outputs(out, scenario, seeds, results, t, how,
                            {'wall_time_s': wall, 'runs_per_s': len(seeds) / wall})
    agg = summary['aggregate']
    print(f'formation RMS median {agg["formation_rms"].get("p50")}, 95 % '
          f'{agg["formation_rms"].get("p95")}; fault RMS median {agg["fault_rms"].get("p50")}; '
          f'loss rate {agg["links_total"]["loss_rate"]}')
    print(summary['mean_square_decay']['verdict'])
    print(f'{len(seeds)} runs in {wall:.1f} s ({len(seeds) / wall:.2f} runs/s); wrote '
          f'{out}/montecarlo.json, bands.npz, montecarlo.png')
    return 0


def cmd_check(args) -> int:
    """Load and validate a scenario, print what was checked."""
    scenario = _load(args.scenario)
    report = {'scenario': scenario.name, 'agents': scenario.n_agents,
              'modes': len(scenario.graphs), 'gains': scenario.controller.gains_source,
              'gain_check': scenario.controller.check,
              'uncertainty': scenario.uncertainty_report,
              'interaction': scenario.interaction_report, 'design': scenario.design}
    if not scenario.uniform:
        # One gain check per agent type (each type's controller checked its own gains).
        report['types'] = {
            kind.name: {'agents': [i + 1 for i in kind.members], 'n': kind.model.n,
                        'q': kind.model.q, 'observer': kind.observer.kind,
                        'controller': kind.controller.kind,
                        'gains': kind.controller.gains_source,
                        'gain_check': kind.controller.check, 'payload': kind.payload}
            for kind in scenario.types}
        del report['gains'], report['gain_check']
    if scenario.space is not None and scenario.space.leader is not None:
        report['leader'] = scenario.space.leader + 1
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
    from ft_formation.core.metrics import link_bounds
    from ft_formation.report.bag import scenario_trace_from_bag
    from ft_formation.report.summary import format_headline, write_summary
    _settle_band(args)
    scenario = _load(args.scenario)
    trace = scenario_trace_from_bag(args.bag, scenario)
    out = Path(args.out or Path(args.bag).parent)
    summary = write_summary(trace, out, **link_bounds(scenario), settle_band=args.settle_band)
    print(format_headline(summary))
    return 0


def cmd_reindex(args) -> int:
    """Rebuild a killed recorder's bag: every complete message, an index, metadata.yaml."""
    from ft_formation.report.reindex import reindex
    done = reindex(args.bag)
    print(done.describe())
    for line in done.skipped:
        print(f'  skipped: {line}')
    for topic, count in done.counts.items():
        print(f'  {topic}: {count}')
    return 0


def cmd_studies(args) -> int:
    """Print the paper studies, one line each: name, the paper's reference, the cases."""
    from ft_formation.studies import studies
    for study in studies():
        print(f'{study.name}: {study.paper.reference()} Cases: {", ".join(study.cases)}.')
    return 0


def cmd_methods(args) -> int:
    """Print the registered methods of every slot (``core/registry.py``), one per line."""
    from ft_formation.core import registry
    for kind in registry.KINDS:
        for method in registry.registered(kind):
            former = f' (formerly {", ".join(method.aliases)})' if method.aliases else ''
            print(f'{kind:<10} {method.name}: {method.summary}{former}')
    return 0


def _parse_bags(spec: str | None, where: str) -> dict:
    """Return ``{variant: Path}`` of ``--bag PATH`` or ``--bag variant=PATH,...``."""
    bags = {}
    for item in (spec.split(',') if spec else []):
        variant, _, path = item.rpartition('=')
        if not Path(path).exists():
            raise ConfigError('--bag', f'{path}: no such bag', where)
        bags[variant or None] = Path(path)
    return bags


def cmd_reproduce(args) -> int:
    """
    Write the report of a paper study's cases: the paper's figures and claims against ours.

    ``STUDY`` is a study name (``ft-formation studies``) or one of its scenario files (the
    case it belongs to). ``--bag`` gives bags already recorded (``PATH`` for the case's
    main scenario, or ``variant=PATH,...``); ``--ros`` records them first.
    """
    from ft_formation import studies
    target = args.study
    if target.endswith(('.yaml', '.yml')) or Path(target).is_file():
        found = studies.study_of_scenario(Path(target))
        if found is None:
            _load(target)             # a bad file gets its own one-line error first
            raise ConfigError('STUDY', 'not a scenario of a paper study '
                              '(ft-formation studies lists them)', target)
        study, case, variant = found
        cases = [case]
    else:
        study, variant = studies.find(target), None
        cases = [args.case] if args.case else list(study.cases)
    bags = _parse_bags(args.bag, target)
    if bags and len(cases) != 1:
        raise ConfigError('--bag', 'give --case with --bag (the bags of one case)', target)
    if None in bags:       # a bare PATH: the bag of the given scenario, else the main one
        bags[variant or next(iter(study.cases[cases[0]]))] = bags.pop(None)
    options = studies.Options(duration=args.duration, search=args.search,
                              design=not args.no_design, verify=not args.no_verify,
                              progress=lambda line: print(f'  {line}', flush=True))
    try:
        written = studies.reproduce(study, cases, Path(args.out) if args.out else None,
                                    args.ros, bags, options)
    except studies.RunFailed as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    for path in written:
        print(f'wrote {path}')
    return 0


def cmd_fault(args) -> int:
    """
    Send one live fault command and print the injector's answer.

    Waits until the injector's subscription is matched (``--wait``), sends the command with
    an ``id=`` word, resends it every half second until the answer carrying that id comes
    (the injector applies an id once), prints the answer. Exit 0 accepted, 1 rejected, 2 no
    injector or no answer within ``--timeout``.
    """
    import uuid
    import rclpy
    from ft_formation import schemas
    from ft_formation.ros.qos import message_class, qos_for
    ident = uuid.uuid4().hex[:12]
    text = f'{" ".join(args.command)} id={ident}'
    answers = []
    rclpy.init()
    node = rclpy.create_node('ft_formation_fault_cli')
    try:
        pub = node.create_publisher(message_class('fault_command'),
                                    schemas.topic('fault_command'), qos_for('fault_command'))
        node.create_subscription(
            message_class('fault_response'), schemas.topic('fault_response'),
            lambda msg: answers.append(msg.data) if msg.data.endswith(f'[id={ident}]')
            else None, qos_for('fault_response'))
        deadline = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if pub.get_subscription_count() == 0:
            print(f'error: no fault_injector is listening on {schemas.topic("fault_command")} '
                  f'(waited {args.wait:g} s)', file=sys.stderr)
            return 2
        msg = message_class('fault_command')()
        msg.data = text
        deadline, resend = time.monotonic() + args.timeout, 0.0
        while not answers and time.monotonic() < deadline:
            if time.monotonic() >= resend:
                pub.publish(msg)
                resend = time.monotonic() + 0.5
            rclpy.spin_once(node, timeout_sec=0.05)
        if not answers:
            print(f'error: the fault_injector did not answer within {args.timeout:g} s '
                  f'(command {" ".join(args.command)!r})', file=sys.stderr)
            return 2
        answer = answers[0].rsplit(' [id=', 1)[0]
        print(answer)
        return 0 if answer.startswith('accepted') else 1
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
                   'max_tau': '--max-tau', 'gamma': '--gamma', 'tau_bar': '--tau-bar',
                   'sweep_tau': '--sweep-tau', 'cluster': '--cluster', 'workers': '--workers',
                   'start': '--start'}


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
    if args.sweep_tau:
        _one_blas_thread()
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
    p.add_argument('--settle-band', type=float,
                   help='settling band of the max error (default 5 %% of the initial one)')
    p.add_argument('--seed',
                   help="override the scenario's seed (every random stream derives from it)")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser('montecarlo', help='K runs of a scenario over independent seeds '
                                          '(bands, mean-square decay, statistics)')
    p.add_argument('scenario')
    p.add_argument('--runs', type=int, required=True, help='number of runs K')
    p.add_argument('--seeds', help='comma-separated seeds, one per run')
    p.add_argument('--seed-start', help="first seed of S, S+1, ... (default the scenario's)")
    p.add_argument('--out', help='output directory (default runs/<name>-montecarlo)')
    p.add_argument('--duration', type=float, help='override the scenario duration (s)')
    p.add_argument('--workers', type=int,
                   help='processes of the pool or of the local cluster (default: the cores)')
    p.add_argument('--cluster', metavar='ADDRESS',
                   help="run on Dask: 'local' (a cluster of --workers processes) or a "
                        'scheduler address tcp://host:port')
    p.set_defaults(func=cmd_montecarlo)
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
    p.add_argument('--settle-band', type=float,
                   help='settling band of the max error (default 5 %% of the initial one)')
    p.set_defaults(func=cmd_report)
    p = sub.add_parser('reindex', help="rebuild a killed recorder's bag (index and "
                                       'metadata.yaml from the MCAP file)')
    p.add_argument('bag', help='the bag directory (holding the .mcap file)')
    p.set_defaults(func=cmd_reindex)
    p = sub.add_parser('studies', help='list the paper studies with their references')
    p.set_defaults(func=cmd_studies)
    p = sub.add_parser('methods', help='list the registered observers, controllers, vehicles, '
                                       'allocators')
    p.set_defaults(func=cmd_methods)
    p = sub.add_parser('reproduce', help="report of a paper study's cases (figures, claims, "
                                         'checks)')
    p.add_argument('study', help='a study name (ft-formation studies) or one of its scenarios')
    p.add_argument('--case', help='one case of the study (default: all)')
    p.add_argument('--ros', action='store_true',
                   help="run the case's scenarios over ROS first (scripts/run_formation.sh)")
    p.add_argument('--out', help='output directory (default runs/<study>/<case>)')
    p.add_argument('--bag', help="bags already recorded: PATH (the case's main scenario) or "
                                 'variant=PATH,...')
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
    p.add_argument('--timeout', type=float, default=5.0,
                   help='seconds to wait for its answer once it listens')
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
    p.add_argument('--sweep-tau', metavar='A:B:N',
                   help='smallest gamma at N delay bounds from A to B (or v1,v2,...); '
                        'writes a JSON table (--out) instead of gains')
    p.add_argument('--cluster', metavar='ADDRESS',
                   help="sweep on Dask: 'local' or a scheduler address tcp://host:port")
    p.add_argument('--workers', type=int, help='processes of the sweep (default: the cores)')
    p.add_argument('--start', help='where a local design starts (overrides design.start: '
                                   'spectral_search, from scratch, or type_gains)')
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
