"""Tests of ``ft-formation design`` (seed 000 LMI design from the command line)."""

from pathlib import Path

from ft_formation.cli import main
from ft_formation.core.gains_file import read_gains
import pytest
import yaml

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'
LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

EX1 = YU2024 / 'example1.yaml'
PARAMS = Path(__file__).resolve().parents[1] / 'params'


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


def _seed004(tmp_path, name, **design):
    data = yaml.safe_load((LIU2018 / f'{name}.yaml').read_text())
    data['design'].update(design)
    data['design'] = {k: v for k, v in data['design'].items() if v is not None}
    # The gains files are referenced relative to the scenario: point them at its folder.
    for section in ('observer', 'controller'):
        sec = data[section]
        if 'file' in sec:
            sec['file'] = str(LIU2018 / sec['file'])
        if isinstance(sec.get('gains'), dict) and 'file' in sec['gains']:
            sec['gains']['file'] = str(LIU2018 / sec['gains']['file'])
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_design_seed004_verified_case1_writes_certified_gains(tmp_path, capsys):
    from ft_formation.core.gains_file import read_seed004_gains
    from ft_formation.core.scenario import load_scenario
    out = tmp_path / 'g.yaml'
    path = _seed004(tmp_path, 'case1_verified', out=None)
    assert main(['design', str(path), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'certified ||z||_2 / ||d||_2 <' in text and 'wrote' in text
    gains, meta = read_seed004_gains(out)
    assert set(gains) == {'Kx', 'Kg', 'H', 'J1'}
    assert meta['method'] == 'seed004_verified' and meta['gamma_certified'] > 0
    assert all(st['min_margin'] > 0 for st in meta['steps'])
    # The committed gains file is what this design produces (up to solver tolerance).
    committed, _ = read_seed004_gains(LIU2018 / 'gains' / 'case1_verified.yaml')
    for key in gains:
        np_close = abs(gains[key] - committed[key]).max() <= 1e-3 * max(
            1.0, abs(committed[key]).max())
        assert np_close, key
    # A scenario can use the file it wrote.
    data = yaml.safe_load(path.read_text())
    data['observer']['file'] = str(out)
    data['controller']['gains']['file'] = str(out)
    path.write_text(yaml.safe_dump(data))
    assert load_scenario(path).controller.kind == 'output_coupled_constant'


@pytest.mark.parametrize('method,cause', [
    ('seed004_theorem41', 'rank(C F) = 0 < q = 3'),
    ('seed004_corollary41', 'A Hurwitz'), ('seed004_theorem42', 'LMI (25)')])
def test_design_seed004_printed_infeasible_exit_1(tmp_path, capsys, method, cause):
    name = 'case1_verified' if method.endswith('41') and 'theorem' in method else \
        'case2_verified'
    out = tmp_path / 'g.yaml'
    # solve_if_proven false: the proof suffices here (the solves take minutes).
    path = _seed004(tmp_path, name, method=method, solve_if_proven=False)
    assert main(['design', str(path), '--out', str(out)]) == 1
    text = capsys.readouterr().out
    lines = [ln for ln in text.splitlines() if ln.startswith('infeasible')]
    assert len(lines) == 1 and 'proven infeasible' in lines[0] and not out.exists()
    assert cause in text


@pytest.mark.parametrize('change,key', [
    ({'method': 'seed004_theorem9'}, 'design.method'), ({'colour': 'red'}, 'design.colour'),
    ({'d_box': [2.0, 1.0]}, 'design.d_box'), ({'decay': -1.0}, 'design.decay'),
    ({'Cxc0': [[1, 0]]}, 'design.Cxc0')])
def test_design_seed004_bad_input_exit_2(tmp_path, capsys, change, key):
    path = _seed004(tmp_path, 'case2_verified', **change)
    assert main(['design', str(path), '--out', str(tmp_path / 'g.yaml')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and str(path) in err[0]


def test_design_seed004_rejects_seed000_options(tmp_path, capsys):
    path = _seed004(tmp_path, 'case1_verified')
    assert main(['design', str(path), '--theorem', '1']) == 2
    assert 'seed 000 options' in capsys.readouterr().err


def test_design_list_prints_every_registered_design(capsys):
    """--list: one line per registered design, its name first."""
    from ft_formation.design import registry
    assert main(['design', '--list']) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [m.name for m in registry.methods()]
    assert [line.split()[0] for line in lines] == names
    assert {'seed000_theorem1', 'seed004_verified', 'uio_lmi'} <= set(names)


def test_design_uio_lmi_writes_the_default_uio_gains(tmp_path, capsys):
    """default_uio.yaml: the observer's H, J1 by LMI (15), equal to the committed file."""
    import numpy as np
    from ft_formation.core.gains_file import read_seed004_gains
    params = PARAMS
    out = tmp_path / 'uio.yaml'
    assert main(['design', str(params / 'default_uio.yaml'), '--out', str(out)]) == 0
    assert 'wrote' in capsys.readouterr().out
    gains, meta = read_seed004_gains(out)
    committed, _ = read_seed004_gains(params / 'gains' / 'default_uio_observer.yaml')
    assert meta['method'] == 'uio_lmi' and set(gains) == {'H', 'J1'}
    for key in ('H', 'J1'):
        assert np.allclose(gains[key], committed[key], rtol=1e-9, atol=1e-12)


def test_design_uio_lmi_infeasible_exit_1(tmp_path, capsys):
    """Position-only measurement: rank(C F) < q, one infeasible line and no file."""
    data = yaml.safe_load((PARAMS / 'default_uio.yaml').read_text())
    data['agents']['model']['Cy'] = [[1, 0, 0, 0], [0, 0, 1, 0]]
    del data['observer']['file']
    data['observer']['design'] = 'placement'
    path, out = tmp_path / 'blind.yaml', tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(data))
    assert main(['design', str(path), '--out', str(out)]) == 1
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith('infeasible')]
    assert len(lines) == 1 and 'rank(C F) = 0 < q = 2' in lines[0] and not out.exists()
