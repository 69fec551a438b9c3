"""
The ``jcse2022`` study (issue 9, item 8): listed with its paper, and its report.

The report of Case 1 from 12-s runs: the claims table with our numbers, the printed
gains' stop, the roots of printed vs sign-fixed vs designed gains, the design's one-line
verdict, the designed gains' recorded certificate, the figures. Failing cases of the
claims check: the printed row must say "no", and the designed rows say "no" for a
stopped run, a poor estimate or no tracking.
"""

from pathlib import Path

from ft_formation.studies import find, Options, studies
import pytest


def test_study_is_listed_with_its_paper():
    study = find('jcse2022')
    assert study in studies()
    ref = study.paper.reference()
    assert 'Journal of Control Science and Engineering' in ref and '61973278' in ref
    assert set(study.cases) == {'case1', 'case2'}
    for case in study.cases:
        for variant in study.cases[case]:
            assert study.scenario(case, variant).is_file()


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    study = find('jcse2022')
    out = tmp_path_factory.mktemp('jcse2022')
    return Path(study.report(study, 'case1', out, {}, Options(duration=12.0,
                                                              progress=lambda line: None)))


def test_report_has_claims_roots_design_and_figures(report):
    text = report.read_text()
    assert '| printed gains (46)-(47) estimate and track |' in text
    assert 'run stopped at t = 0.020 s' in text
    assert '| observer error (14) | +1831' in text and '-0.331' in text
    assert '| FTC closed loop (36) | +6.698' in text and '-0.2863' in text
    assert 'infeasible: observer (Theorem 1)' in text and '(exit code 1)' in text
    assert '| loop | printed gains | sign-fixed gains | designed gains |' in text
    assert '## Designed gains (delay-dependent' in text and 'certified levels at d = 2' in text
    for name in ('fault_estimation.png', 'outputs.png', 'fault_estimation_designed.png',
                 'outputs_designed.png'):
        assert (report.parent / name).is_file()


def test_report_puts_the_design_from_scratch_beside_the_designed_gains(report):
    """The from-scratch section: its own run, both levels, both roots, the metrics."""
    text = report.read_text()
    section = text[text.index('## Designed from scratch'):]
    assert '--start spectral_search' in section
    lines = section.splitlines()
    for prefix in ('| certified level, observer', '| certified level, FTC',
                   '| rightmost root, observer error (14)', '| rightmost root, FTC closed',
                   '| RMS of e_f on [10, 100] s', '| tracking RMS'):
        row = next(line for line in lines if line.startswith(prefix))
        assert len(row.split('|')) == 5, row
    for prefix in ('| rightmost root, observer error (14)', '| rightmost root, FTC closed'):
        row = next(line for line in lines if line.startswith(prefix))
        assert row.split('|')[3].strip().startswith('-'), row      # from scratch: stable
    assert (report.parent / 'jcse2022_case1_designed_from_scratch.yaml').is_file()
    assert 'meets the paper' in section


def test_the_from_scratch_section_says_when_its_gains_are_missing(tmp_path):
    """Failing case: no gains file: one line says so; nothing is run."""
    from ft_formation.studies import find
    from ft_formation.studies.jcse2022.from_scratch import scratch_section
    study = find('jcse2022')
    lines = scratch_section(study.scenario('case1', 'designed'), tmp_path, 1.0, {}, {},
                            None, lambda line: None, gains=tmp_path / 'none.yaml')
    assert lines[-1].startswith('(no gains designed from scratch:')


def test_printed_row_does_not_hold(report):
    row = next(line for line in report.read_text().splitlines()
               if line.startswith('| printed gains'))
    assert row.rstrip().endswith('| no |')


def test_designed_rows_hold_and_their_roots_are_negative(report):
    """
    The designed gains track (the row says yes) and both loops' roots are < 0.

    The fhat row is only present: in a 12-s run its "steady" window starts at 10 s, the
    fault's onset (the full run's starts at 30 s).
    """
    lines = report.read_text().splitlines()
    assert any(line.startswith('| fhat follows f (designed') for line in lines)
    prefix = '| with FTC the followers track (designed'
    row = next(line for line in lines if line.startswith(prefix))
    assert row.rstrip().endswith('| yes |')
    for name in ('| observer error (14) |', '| FTC closed loop (36) |'):
        row = next(line for line in lines if line.startswith(name))
        designed = row.split('|')[4].strip()
        assert designed.startswith('-'), row


def test_designed_rows_say_no_when_they_do_not_hold():
    """Failing cases of the designed rows: a stopped run, a poor estimate, no tracking."""
    from ft_formation.studies.jcse2022.report import _designed_rows
    assert _designed_rows({'stopped': {'message': 'run stopped'}}, {}, {})[0].endswith('| no |')
    row = {'settling_s': {2: 1.0, 5: 1.0}, 'steady_ef': {2: 0.05, 5: 0.5},
           'fault_size': {2: 1.0, 5: 2.0}, 'rms_ef': {2: 0.1, 5: 0.1},
           'false_alarm': {3: 0.0, 4: 0.0}, 'track_late': 1.0, 'track_rms': 1.0}
    lines = _designed_rows(row, {'z_over_w': 1.0, 'e_over_dbar': 3.0}, {'track_late': 1.5})
    assert [line.rstrip().endswith('| no |') for line in lines[:2]] == [True, True]
    assert 'consistent' in lines[2] and lines[3].split('|')[4].strip().startswith('no')
    row['steady_ef'][5] = 0.1
    lines = _designed_rows(row, {'z_over_w': 1.0, 'e_over_dbar': 1.0}, {'track_late': 3.0})
    assert [line.rstrip().endswith('| yes |') for line in lines[:2]] == [True, True]
