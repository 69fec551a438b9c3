"""
Study ``jcse2022``: fault estimation and dynamic-compensation FTC with a state delay.

The paper's example (Sec. 5): a leader and four followers with a constant state delay
d = 2 on a pinned directed ring, Case 1 (constant faults) and Case 2 (time-varying
faults), each with the printed gains (which diverge), the sign-fixed printed gains, the
gains of our delay-dependent design (``design/delay_dependent_lmi.py``), and the
sign-fixed gains without FTC. Every reading of the garbled paper and every choice
(r(t), d_i(t), initial states, histories) is in the scenario headers (``scenarios/``);
the report code is ``report.py``.

The folder is named after the venue and year: the authors are neither in the OCR text
(it starts at the abstract) nor in the sources reached while writing it; rename it to
``<first author><year>`` when they are known.

Methods used from the library: vehicle ``linear_state_delay``; observer
``relative_error_fault_observer``; controllers ``dynamic_compensation_ftc`` and
``open_loop`` (the leader); the design ``delay_fe_ftc_lmi`` and the root check of
``ft_formation/design/delay_roots.py``.
"""

from pathlib import Path

from ft_formation.studies import Paper, Study

PAPER = Paper(
    authors=('[authors not in the OCR text]',),
    title='[title not in the OCR text] Fault diagnosis and fault-tolerant control of '
          'leader-follower multi-agent systems with time delay under a directed graph',
    venue='Journal of Control Science and Engineering, article 1850090', year=2022,
    doi='10.1155/2022/1850090',
    note='(NSFC grant 61973278; DOI inferred from the publisher page '
         'hindawi.com/journals/jcse/2022/1850090)')


def _report(study, case, out, bags, options):
    """Write one case's report from offline runs of its variants (and their ROS bags)."""
    from ft_formation.studies.jcse2022.report import VARIANTS, write_report
    paths = {variant: study.scenario(case, variant) for variant in VARIANTS}
    return write_report(paths, Path(out), f'ft-formation reproduce {study.name} --case {case}',
                        duration=options.duration, design=options.design,
                        progress=options.progress, bags=bags)


STUDY = Study(
    name='jcse2022', paper=PAPER,
    summary='distributed fault estimation (relative estimation error) and dynamic-'
            'compensation FTC of a leader-follower team with a state delay d = 2',
    cases={f'case{k}': {'signfixed': f'case{k}_signfixed.yaml',
                        'printed': f'case{k}_printed.yaml',
                        'designed': f'case{k}_designed.yaml',
                        'signfixed_noftc': f'case{k}_signfixed_noftc.yaml'} for k in (1, 2)},
    report=_report, directory=Path(__file__).resolve().parent)
