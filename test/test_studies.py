"""
Paper studies (``ft_formation/studies``): listed with their papers, reproduced by name.

``ft-formation studies`` prints one line per study with its paper's reference;
``ft-formation reproduce STUDY [--case C] [--ros]`` writes a case's report; bad names are one
line and exit 2.
"""

import os
from pathlib import Path
import subprocess
import sys
import warnings

from ft_formation import cli, studies
from ft_formation.launch_util import isolated_ros_env
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_studies_are_found_with_their_papers(capsys):
    found = {s.name: s for s in studies.studies()}
    assert set(found) >= {'yu2024', 'liu2018'}
    assert found['yu2024'].paper.doi == '10.3390/drones8120778'
    assert found['liu2018'].paper.doi == '10.1109/TCNS.2018.2860460'
    assert cli.main(['studies']) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(found)
    for line in lines:
        name = line.split(':')[0]
        assert found[name].paper.doi in line and found[name].paper.title in line


def test_every_case_scenario_exists_and_loads():
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        from ft_formation.core.scenario import load_scenario
        for study in studies.studies():
            assert study.cases, study.name
            for case, variants in study.cases.items():
                for variant in variants:
                    path = study.scenario(case, variant)
                    assert load_scenario(path).n_agents >= 1
                    assert study.case_of(path) == (case, variant)
                    assert studies.study_of_scenario(path)[0] is study


def test_a_checkout_copy_of_a_study_scenario_is_the_study_s(tmp_path):
    """The installed command sees the checkout's scenario as the installed study's."""
    copy = tmp_path / 'checkout' / 'liu2018' / 'scenarios' / 'case1_verified.yaml'
    copy.parent.mkdir(parents=True)
    copy.write_text('')
    study, case, variant = studies.study_of_scenario(copy)
    assert (study.name, case, variant) == ('liu2018', 'case1', 'verified')
    other = tmp_path / 'elsewhere' / 'case1_verified.yaml'
    other.parent.mkdir()
    other.write_text('')
    assert studies.study_of_scenario(other) is None


def test_the_library_never_imports_a_study():
    """Studies depend on the library, never the other way round."""
    for folder in ('core', 'design', 'nodes', 'ros', 'report'):
        for path in (REPO / 'ft_formation' / folder).rglob('*.py'):
            assert 'ft_formation.studies' not in path.read_text(), path


def test_reference_of_a_long_author_list():
    paper = studies.Paper(('A', 'B', 'C', 'D'), 'T', 'V 1(2), 3', 2020, doi='10.1/x',
                          note='Grant 42.')
    assert paper.reference() == 'A et al. (2020). T. V 1(2), 3. doi:10.1/x Grant 42.'
    assert studies.Paper(('A', 'B'), 'T', 'V', 2020).reference() == 'A, B (2020). T. V.'


@pytest.mark.parametrize('argv, key', [
    (['reproduce', 'nope'], "STUDY: unknown study 'nope'"),
    (['reproduce', 'yu2024', '--case', 'example9'], "--case: unknown case 'example9'"),
    (['reproduce', str(REPO / 'params' / 'default.yaml')], 'not a scenario of a paper study'),
    (['reproduce', 'yu2024', '--bag', str(REPO)], '--bag: give --case'),
    (['reproduce', 'yu2024', '--case', 'example1', '--bag', '/nonexistent/bag'],
     'no such bag'),
])
def test_bad_reproduce_requests_are_one_line(argv, key, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err


@pytest.mark.slow
def test_reproduce_a_case_by_study_name(tmp_path, capsys):
    rc = cli.main(['reproduce', 'yu2024', '--case', 'example1', '--duration', '3',
                   '--no-verify', '--no-design', '--out', str(tmp_path)])
    assert rc == 0
    text = (tmp_path / 'report.md').read_text()
    assert 'ft-formation reproduce yu2024 --case example1' in text
    assert f'wrote {tmp_path / "report.md"}' in capsys.readouterr().out


@pytest.mark.ros
@pytest.mark.slow
def test_reproduce_with_ros_runs_the_case_over_ros(tmp_path):
    env = dict(isolated_ros_env())
    env['PYTHONPATH'] = f'{REPO}{os.pathsep}{env.get("PYTHONPATH", "")}'
    proc = subprocess.run(
        [sys.executable, '-m', 'ft_formation.cli', 'reproduce', 'yu2024', '--case',
         'example1', '--ros', '--duration', '6', '--no-verify', '--no-design', '--out',
         str(tmp_path)], env=env, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert list((tmp_path / 'ros_main' / 'bag').glob('*.mcap'))
    text = (tmp_path / 'report.md').read_text()
    assert 'ROS' in text and 'run_formation.sh --scenario' in text


def test_a_case_names_the_checkout_copy_when_there_is_one(tmp_path, monkeypatch):
    study = studies.find('yu2024')
    monkeypatch.delenv('FT_REPO', raising=False)
    assert study.scenario('example1') == study.directory / 'scenarios' / 'example1.yaml'
    copy = tmp_path / 'ft_formation' / 'studies' / 'yu2024' / 'scenarios' / 'example1.yaml'
    monkeypatch.setenv('FT_REPO', str(tmp_path))
    assert study.scenario('example1') == study.directory / 'scenarios' / 'example1.yaml'
    copy.parent.mkdir(parents=True)
    copy.write_text('')
    assert study.scenario('example1') == copy
