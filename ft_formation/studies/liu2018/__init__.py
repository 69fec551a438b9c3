"""
Study ``liu2018``: hierarchical fault estimation and FTC of Liu, Jiang, Patton, Zhang (2018).

The paper's two cases (Sec. V): three quadrotor attitude agents (Case 1, constant
coupling law) and a three-machine power system with physical interaction (Case 2,
node-adaptive law), each with the paper's printed gains, ref. [15]'s decentralised
baseline and our verified design. Every reading of the OCR-damaged paper is in the
scenario headers (``scenarios/``); the report code is ``report.py``.

Methods used from the library: observer ``uio``; controllers ``output_coupled_constant``,
``output_coupled_adaptive``, ``decentralised_ftc``; the printed and verified designs of
``ft_formation/design``.
"""

from pathlib import Path

from ft_formation.studies import Paper, Study

PAPER = Paper(
    authors=('C. Liu', 'B. Jiang', 'R. J. Patton', 'K. Zhang'),
    title='Hierarchical structure-based fault estimation and fault-tolerant control for '
          'multi-agent systems',
    venue='IEEE Transactions on Control of Network Systems', year=2018,
    doi='10.1109/TCNS.2018.2860460')


def _report(study, case, out, bags, options):
    """Write one case's report (``report.reproduce``: four variants offline, bags compared)."""
    from ft_formation.studies.liu2018 import report
    spec = ','.join(f'{variant}={path}' for variant, path in bags.items()) or None
    return report.reproduce(
        study.scenario(case, 'printed'), out=out, bags=spec, duration=options.duration,
        design=options.design, solve=options.search, certify=options.verify,
        progress=options.progress,
        command=f'ft-formation reproduce {study.name} --case {case}')


STUDY = Study(
    name='liu2018', paper=PAPER,
    summary='UIO fault estimation and output-coupled FTC, constant and node-adaptive '
            'coupling, two cases with printed and verified gains',
    cases={f'case{k}': {'printed': f'case{k}_printed.yaml', 'verified': f'case{k}_verified.yaml'}
           for k in (1, 2)},
    report=_report, directory=Path(__file__).resolve().parent)
