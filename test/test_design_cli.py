"""Tests of ``ft-formation design`` (seed 000 LMI design from the command line)."""

from pathlib import Path

from ft_formation.cli import main
from ft_formation.core.gains_file import read_gains
import pytest
import yaml

EX1 = Path(__file__).resolve().parents[1] / 'params' / 'seed000_example1.yaml'


def _scenario(tmp_path, **design):
    data = yaml.safe_load(EX1.read_text())
    data['design'].update(design)
    data['design'] = {k: v for k, v in data['design'].items() if v is not None}
    path = tmp_path / 'ex1.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_design_example1_writes_gains(tmp_path, capsys):
    out = tmp_path / 'g.yaml'
    assert main(['design', str(_scenario(tmp_path)), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'margin' in text and 'K1 =' in text and 'solver:' in text
    K1s, K2s, meta = read_gains(out)
    assert len(K1s) == 1 and meta['design']['theorem'] == 1
    assert min(meta['design']['margins'].values()) > 0


def test_design_infeasible_exit_1(tmp_path, capsys):
    out = tmp_path / 'g.yaml'
    assert main(['design', str(_scenario(tmp_path)), '--gamma', '0.01', '--out',
                 str(out)]) == 1
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith('infeasible')]
    assert len(lines) == 1 and not out.exists()


@pytest.mark.parametrize('change,key', [
    ({'tau_bar': None}, 'design.tau_bar'), ({'mu_bar': 1.2}, 'design.mu_bar'),
    ({'E': [[1, 0, 0]], 'G_a': [[1, 0, 0]]}, 'design.E'), ({'colour': 'red'}, 'design.colour')])
def test_design_bad_input_exit_2(tmp_path, capsys, change, key):
    path = _scenario(tmp_path, **change)
    assert main(['design', str(path), '--out', str(tmp_path / 'g.yaml')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and str(path) in err[0]
