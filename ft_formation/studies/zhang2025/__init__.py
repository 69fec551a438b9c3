"""
Study ``zhang2025``: quadrotor formation with an RBF-NN ESO and adaptive sliding-mode FTC.

Zhang et al. (2025), Sec. 5: one leader trajectory and three quadrotor followers (position
loop), whole-vector loss of effectiveness at 10 s, a sinusoidal disturbance, 0-40 s. One
case, ``sec5``: the law as printed and with the nominal-input fix of the NNESO, and the
fully distributed law (the distributed variant of the term ``A^-1 O e'`` with ``P_0d''``
received, not declared), these three also over ROS with ``--ros``; offline also the
distributed variant with ``P_0d''`` declared and the two ablations. Every reading of the
sign-stripped paper is in the scenario headers (``scenarios/``); the report code is
``report.py``.

Methods used from the library: vehicles ``linear`` (the followers) and ``trajectory`` (the
leader), observer ``nn_eso``, controllers ``adaptive_sliding_mode`` and ``open_loop``.
"""

import dataclasses
from pathlib import Path

from ft_formation.studies import Paper, Study

PAPER = Paper(
    authors=('Z. Zhang', 'Y. Liu', 'P. Si', 'H. Ma', 'H. Wang'),
    title='Fault-tolerant-based neural network ESO adaptive sliding mode tracking control '
          'for QUAVs used in education and teaching under disturbances',
    venue='Drones 9(9), 630', year=2025, doi='10.3390/drones9090630')

#: The variants the report compares, in its order (the case's run over ROS).
VARIANTS = {'fixed': 'fixed.yaml', 'printed': 'printed.yaml',
            'distributed_fixed': 'distributed_fixed.yaml',
            'distributed_fixed_received': 'distributed_fixed_received.yaml',
            'distributed_printed': 'distributed_printed.yaml',
            'without_eso': 'without_eso.yaml', 'without_rbfnn': 'without_rbfnn.yaml'}


def _report(study, case, out, bags, options):
    """Write the case's report from offline runs of every variant (and the ROS bags given)."""
    from ft_formation.core.engine import simulate
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import agent_timing, scenario_trace_from_bag
    from ft_formation.studies.zhang2025.report import write_report
    import warnings
    runs, ros, timing = {}, {}, {}
    for variant, name in VARIANTS.items():
        path = study.directory / 'scenarios' / name
        if variant in study.cases[case]:
            path = study.scenario(case, variant)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')      # Table 2's gain condition: in the report
            scenario = load_scenario(path)
        if options.duration:
            scenario = dataclasses.replace(scenario, duration=options.duration)
        options.progress(f'{scenario.name}: offline run ({scenario.duration} s)')
        runs[variant] = (scenario, simulate(scenario))
        if variant in bags:
            ros[variant] = scenario_trace_from_bag(bags[variant], scenario)
            timing[variant] = agent_timing(bags[variant])
    return write_report(runs, Path(out), ros, f'ft-formation reproduce {study.name}', timing)


STUDY = Study(
    name='zhang2025', paper=PAPER,
    summary='quadrotor leader-follower formation: RBF-NN ESO, adaptive fault observer a = '
            '1/rho, adaptive sliding-mode law; printed, fixed, distributed, two ablations',
    cases={'sec5': {'fixed': 'fixed.yaml', 'printed': 'printed.yaml',
                    'distributed_fixed_received': 'distributed_fixed_received.yaml'}},
    report=_report, directory=Path(__file__).resolve().parent)
