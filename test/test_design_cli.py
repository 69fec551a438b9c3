"""Tests of ``ft-formation design`` (seed 000 LMI design from the command line)."""

from pathlib import Path
import warnings

from ft_formation.cli import main
from ft_formation.core.gains_file import read_gains_file
import pytest
import yaml

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'
LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

EX1 = YU2024 / 'example1.yaml'
PARAMS = Path(__file__).resolve().parents[1] / 'params'
#: Former ``design.method`` -> its name (the former ones work for one release).
NEW_NAMES = {'seed000_theorem1': 'delayed_consensus_hinf_known_rates',
             'seed000_theorem2': 'delayed_consensus_hinf_rate_bounds',
             'seed000_theorem3': 'delayed_consensus_hinf_uncertain_faults',
             'seed004_theorem41': 'output_coupled_constant_lmi',
             'seed004_theorem42': 'output_coupled_adaptive_lmi',
             'seed004_corollary41': 'output_coupled_adaptive_lmi_lambda2',
             'seed004_verified': 'output_coupled_verified'}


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
    found = read_gains_file(out, accept=('delayed_consensus_tracker',))
    assert len(found.per_mode('K1')) == 1 and found.meta['theorem'] == 1
    assert min(found.meta['margins'].values()) > 0
    assert (found.version, found.kind, found.method) == (
        'ft_formation/gains v2', 'delayed_consensus_tracker', 'delayed_consensus_hinf_known_rates')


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
    from ft_formation.core.scenario import load_scenario
    out = tmp_path / 'g.yaml'
    path = _seed004(tmp_path, 'case1_verified', out=None)
    assert main(['design', str(path), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'certified ||z||_2 / ||d||_2 <' in text and 'wrote' in text
    found = read_gains_file(out)
    gains, meta = found.gains, found.meta
    assert set(gains) == {'Kx', 'Kg', 'H', 'J1'} and found.kind == 'output_coupled_constant'
    assert found.method == 'output_coupled_verified' and meta['gamma_certified'] > 0
    assert all(st['min_margin'] > 0 for st in meta['steps'])
    # The committed gains file is what this design produces: K_x (an SDP) to solver
    # tolerance; K_g comes from a Nelder-Mead local search of the non-smooth spectral
    # abscissa (a heuristic, step 3) whose path follows the last bits of LAPACK's
    # eigenvalues (numpy 2.4.6 / scipy 1.17.1 moved it by 0.36 from the committed one), and
    # H, J1 are designed around it: for those the certified level must stay close.
    committed = read_gains_file(LIU2018 / 'gains' / 'case1_verified.yaml')
    kx = committed.gains['Kx']
    assert abs(gains['Kx'] - kx).max() <= 1e-3 * max(1.0, abs(kx).max())
    ratio = meta['gamma_certified'] / committed.meta['gamma_certified']
    assert 0.8 <= ratio <= 1.25, (meta['gamma_certified'], committed.meta['gamma_certified'])
    assert meta['gamma_baseline'] == pytest.approx(committed.meta['gamma_baseline'], rel=1e-3)
    # A scenario can use the file it wrote.
    data = yaml.safe_load(path.read_text())
    data['observer']['file'] = str(out)
    data['controller']['gains']['file'] = str(out)
    path.write_text(yaml.safe_dump(data))
    assert load_scenario(path).controller.kind == 'output_coupled_constant'


@pytest.mark.parametrize('method,case,cause', [
    ('output_coupled_constant_lmi', 1, 'rank(C F) = 0 < q = 3'),
    ('output_coupled_adaptive_lmi_lambda2', 2, 'A Hurwitz'),
    ('output_coupled_adaptive_lmi', 2, 'LMI (25)')])
def test_design_seed004_printed_infeasible_exit_1(tmp_path, capsys, method, case, cause):
    name = f'case{case}_verified'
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
    assert 'delayed-consensus H-inf options' in capsys.readouterr().err


def test_design_seed004_rejects_the_delayed_fe_ftc_start(tmp_path, capsys):
    path = _seed004(tmp_path, 'case1_verified')
    assert main(['design', str(path), '--start', 'spectral_search']) == 2
    assert '--start: delayed fault estimation / FTC options' in capsys.readouterr().err


def test_design_list_prints_every_registered_design(capsys):
    """--list: one line per registered design, its name first, then its former name."""
    from ft_formation.design import registry
    assert main(['design', '--list']) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [m.name for m in registry.methods()]
    assert [line.split()[0] for line in lines] == names
    assert set(NEW_NAMES.values()) | {'uio_lmi', 'delay_fe_ftc_lmi',
                                      'delay_dependent_fe_ftc'} == set(names)
    for old, new in NEW_NAMES.items():
        assert next(ln for ln in lines if ln.split()[0] == new).endswith(f'(formerly {old})')
    assert not any('formerly' in ln for ln in lines if ln.startswith('uio_lmi '))
    assert registry.DEFAULT_METHOD == 'delayed_consensus_hinf_known_rates'


def test_design_uio_lmi_writes_the_default_uio_gains(tmp_path, capsys):
    """default_uio.yaml: the observer's H, J1 by LMI (15), equal to the committed file."""
    import numpy as np
    params = PARAMS
    out = tmp_path / 'uio.yaml'
    assert main(['design', str(params / 'default_uio.yaml'), '--out', str(out)]) == 0
    assert 'wrote' in capsys.readouterr().out
    found = read_gains_file(out)
    gains = found.gains
    committed = read_gains_file(params / 'gains' / 'default_uio_observer.yaml').gains
    assert found.method == 'uio_lmi' and found.kind == 'uio' and set(gains) == {'H', 'J1'}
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


@pytest.fixture
def unwarned(monkeypatch):
    """Forget which former design names this process has already warned about."""
    from ft_formation.design import registry
    monkeypatch.setattr(registry, '_WARNED', set())


def _deprecations(caught) -> list:
    return [str(w.message) for w in caught
            if issubclass(w.category, FutureWarning) and 'design.method' in str(w.message)]


@pytest.mark.parametrize('old,new', sorted(NEW_NAMES.items()))
def test_former_design_name_resolves_with_one_warning_line(unwarned, old, new):
    """A former name returns the renamed method, with one FutureWarning line naming it."""
    from ft_formation.design import registry
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert registry.lookup(old).name == new
        assert registry.lookup(old).name == new      # resolved again by the design it runs
    lines = _deprecations(caught)
    assert len(lines) == 1 and repr(old) in lines[0] and repr(new) in lines[0]
    assert '\n' not in lines[0] and old in registry.lookup(new).aliases
    with warnings.catch_warnings():
        warnings.simplefilter('error')                # the new name: no warning at all
        assert registry.lookup(new).name == new


def test_design_by_former_name_warns_once_and_records_the_new_name(tmp_path, capsys, unwarned):
    """design.method: seed000_theorem1 designs as before; one warning; the file says the name."""
    out = tmp_path / 'g.yaml'
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        path = _scenario(tmp_path, method='seed000_theorem1')
        assert main(['design', str(path), '--out', str(out)]) == 0
    lines = _deprecations(caught)
    assert len(lines) == 1 and "'delayed_consensus_hinf_known_rates'" in lines[0]
    assert read_gains_file(out).method == 'delayed_consensus_hinf_known_rates'
    assert 'delayed_consensus_hinf_known_rates (seed 000, Theorem 1)' in capsys.readouterr().out


def test_design_by_new_name_and_by_theorem_option(tmp_path, capsys):
    """The new name designs without a warning; --theorem 2 picks Theorem 2's method."""
    out = tmp_path / 'g.yaml'
    path = _scenario(tmp_path, method='delayed_consensus_hinf_known_rates')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert main(['design', str(path), '--out', str(out)]) == 0
    assert not _deprecations(caught)
    assert read_gains_file(out).meta['theorem'] == 1
    assert main(['design', str(path), '--theorem', '2', '--out', str(out)]) == 0
    assert 'delayed_consensus_hinf_rate_bounds (seed 000, Theorem 2)' in capsys.readouterr().out
    found = read_gains_file(out)
    assert found.method == 'delayed_consensus_hinf_rate_bounds' and found.meta['theorem'] == 2


def test_design_method_of_another_kind_is_bad_input():
    """theorem_of and method_of take the names of their own designs only (resolved)."""
    from ft_formation.core.errors import ConfigError
    from ft_formation.design import delayed_consensus_hinf as dc
    from ft_formation.design import output_coupled_ftc_scenario as oc
    assert dc.theorem_of(None) == 1
    assert dc.theorem_of('delayed_consensus_hinf_uncertain_faults') == 3
    assert oc.method_of({'method': 'output_coupled_adaptive_lmi_lambda2'}) == \
        'output_coupled_adaptive_lmi_lambda2'
    with pytest.raises(ConfigError, match='not a delayed-consensus H-inf design'):
        dc.theorem_of('output_coupled_verified')
    with pytest.raises(ConfigError, match="got 'uio_lmi'") as err:
        oc.method_of({'method': 'uio_lmi'})
    assert err.value.key == 'design.method'
