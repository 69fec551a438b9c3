"""
``ft-formation design`` with ``design.method: delay_dependent_fe_ftc`` (issue 9, items 5-6).

On a leader and ONE pinned follower of the paper's plant (``H = [1]``, small LMIs, a few
seconds): exit 0 with gains certified at ``d = 2`` by the descriptor/Jensen functional,
whose rightmost characteristic roots (independent of the LMI) are negative; the failing
cases: the root check and the numpy certificate both refute the designed observer with
``D_f`` negated; exit 1 (one line) for the printed (unstable) start and for a level that
cannot be reached (the observer's ``||z|| / ||w||`` is >= 1: ``e_f = f - fhat`` passes
``f`` through); exit 2 for bad input. A property test: the loop layout of the design
agrees with the root check's closed loops (Eqs. (14), (36)) for random gains.
"""

from pathlib import Path
from types import SimpleNamespace

from ft_formation.cli import main
from ft_formation.core.gains_file import read_gains_file
from ft_formation.design.delay_dependent_fe_ftc_scenario import loops
from ft_formation.design.delay_dependent_lmi import analyse, certificate, closed_loop
from ft_formation.design.delay_roots import (
    ftc_closed_loop, observer_error_system, rightmost_roots)
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
import pytest
import yaml

SCEN = (Path(__file__).resolve().parents[1] / 'ft_formation' / 'studies' / 'jcse2022'
        / 'scenarios' / 'design_delay_dependent.yaml')


def _pair(tmp_path, printed=False, **design):
    """Leader and one pinned follower of the paper's example, with ``design`` keys."""
    data = yaml.safe_load(SCEN.read_text())
    data['agents']['members'] = data['agents']['members'][:2]
    data['agents']['initial_states'] = data['agents']['initial_states'][:2]
    data['agents']['disturbance'] = data['agents']['disturbance'][:2]
    data['graphs']['modes'][0]['edges'] = [[2, 1, 1.0]]
    data['faults'] = data['faults'][:1]
    if printed:
        follower = data['agents']['types']['follower']
        follower['observer']['D_f'] = [[-86.8803, -114.7595]]
    data['design'].update({'iterations': 1, **design})
    data['design'] = {k: v for k, v in data['design'].items() if v is not None}
    path = tmp_path / 'pair.yaml'
    path.write_text(yaml.safe_dump(data))
    return path, data


@pytest.fixture(scope='module')
def designed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('dd')
    path, data = _pair(tmp)
    out = tmp / 'gains.yaml'
    assert main(['design', str(path), '--out', str(out)]) == 0
    return read_gains_file(out, accept=('dynamic_compensation_ftc',)), data


def _model(data):
    model = data['agents']['types']['follower']['model']
    keys = {'A': 'A', 'A_d': 'A_d', 'B': 'B', 'E_fault': 'E', 'C': 'C', 'Cy': 'Cy'}
    return SimpleNamespace(**{k: np.array(model[v], float) for k, v in keys.items()})


def _loops(data):
    return loops(_model(data), np.array([[1.0]]))


def _square(A0, A_dx):
    """Return the loop with its delayed matrix on all of ``zeta`` (zero compensator columns)."""
    return A0, np.hstack([A_dx, np.zeros((A0.shape[0], A0.shape[0] - A_dx.shape[1]))])


def _K(gains, suffix):
    return {k: np.asarray(gains[f'{k}_{suffix}'], float) for k in 'DCBA'}


def test_writes_certified_gains_within_the_levels(designed):
    found, _ = designed
    assert set(found.gains) == {'A_f', 'B_f', 'C_f', 'D_f', 'A_k', 'B_k', 'C_k', 'D_k'}
    assert min(found.meta['margins'].values()) > 0
    level = found.meta['level']
    assert 1.0 <= level['observer'] <= 2.5 and 0.0 < level['FTC'] <= 2.0
    for history in found.meta['history'].values():    # the iteration never raises it
        assert all(b <= a * (1 + 1e-6) for a, b in zip(history, history[1:]))


def test_designed_loops_have_roots_in_the_left_half_plane(designed):
    """Independent of the LMI: rightmost roots at d = 2 (collocation + Newton)."""
    found, data = designed
    for name, suffix in (('observer', 'f'), ('FTC', 'k')):
        A0, A1 = _square(*closed_loop(_loops(data)[name], _K(found.gains, suffix))[:2])
        assert rightmost_roots(A0, A1, 2.0, count=1, m=20)[0]['root'].real < 0


def test_root_check_and_certificate_refute_a_destabilised_observer(designed):
    """Failing case: with -D_f the observer error system is unstable, and not certified."""
    found, data = designed
    loop = _loops(data)['observer']
    K = _K(found.gains, 'f')
    beta, mult = analyse(loop, K, 2.0)
    assert beta is not None and all(c.ok for c in certificate(loop, K, mult, 2.0, 1.01 * beta))
    K['D'] = -K['D']
    A0, A1 = _square(*closed_loop(loop, K)[:2])
    assert rightmost_roots(A0, A1, 2.0, count=1, m=20)[0]['root'].real > 0
    assert not certificate(loop, K, mult, 2.0, 1.01 * beta)[0].ok


def test_printed_start_exit_1_one_line(tmp_path, capsys):
    path, _ = _pair(tmp_path, printed=True, iterations=0)
    assert main(['design', str(path), '--out', str(tmp_path / 'never.yaml')]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith('infeasible: observer: the starting gains are not certified')
    assert not (tmp_path / 'never.yaml').exists()


def test_unreachable_level_exit_1_names_the_best(tmp_path, capsys):
    path, _ = _pair(tmp_path, delta1=0.5, iterations=0)
    assert main(['design', str(path), '--out', str(tmp_path / 'never.yaml')]) == 1
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith('infeasible: observer: best certified level') and '> 0.5' in last


@pytest.mark.parametrize('design, key', [({'delta1': -1}, 'design.delta1'),
                                         ({'gamma1': 'x'}, 'design.gamma1'),
                                         ({'iterations': 1.5}, 'design.iterations'),
                                         ({'step': 2}, 'design.step'),
                                         ({'delta2': 1}, 'design.delta2')])
def test_bad_input_exit_2(tmp_path, capsys, design, key):
    path, _ = _pair(tmp_path, **design)
    assert main(['design', str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert key in err and len(err.splitlines()) == 1


_gain = arrays(float, (3, 3), elements=st.floats(-5, 5))


@settings(max_examples=25, deadline=None)
@given(_gain, _gain, st.floats(-50, 50), st.floats(-50, 50))
def test_loop_layout_matches_the_root_checks_loops(A_c, B_c, d1, d2):
    """Eqs. (14)-(15) and (36)-(37) of the root check = the design's layout, any gains."""
    rng = np.random.default_rng(0)
    H = np.array([[1.0, 0, 0, -1], [-1, 1, 0, 0], [0, -1, 1, 0], [0, 0, -1, 1]])
    H += np.diag([1.0, 0, 1, 0])
    model = _model(yaml.safe_load(SCEN.read_text()))
    A, A_d, B, C = model.A, model.A_d, model.B, model.Cy
    K = {'A': A_c, 'B': B_c[:, :2], 'C': rng.normal(size=(1, 3)), 'D': np.array([[d1, d2]])}
    mine = loops(model, H)
    obs = observer_error_system(A, A_d, B, C, H, K['A'], K['B'], K['C'], K['D'])
    ftc = ftc_closed_loop(A, A_d, B, C, H, K['A'], K['B'], K['C'], K['D'])
    for name, ref in (('observer', obs), ('FTC', ftc)):
        got = closed_loop(mine[name], K)
        np.testing.assert_allclose(got[0], ref[0], atol=1e-12)
        np.testing.assert_allclose(got[1][:, :12], ref[1][:, :12], atol=1e-12)
        assert not np.allclose(closed_loop(mine[name], {**K, 'D': K['D'] + 1})[0], ref[0])


def test_from_scratch_writes_certified_gains_no_printed_gain_in_it(tmp_path):
    """
    ``start: spectral_search``: a static start from the plant alone, then the iteration.

    The follower type's gains are replaced by garbage first (the printed, unstable
    D_f): a design that used them could not be certified.
    """
    path, data = _pair(tmp_path, printed=True, start='spectral_search')
    out = tmp_path / 'scratch.yaml'
    assert main(['design', str(path), '--out', str(out)]) == 0
    found = read_gains_file(out, accept=('dynamic_compensation_ftc',))
    assert found.meta['start'] == 'spectral_search'
    level = found.meta['level']
    assert 1.0 <= level['observer'] <= 2.5 and 0.0 < level['FTC'] <= 2.0
    start = found.meta['start_gains']['observer']
    assert np.allclose(start['B'], 0) and np.allclose(start['A'], -np.eye(3))
    for name, suffix in (('observer', 'f'), ('FTC', 'k')):
        A0, A1 = _square(*closed_loop(_loops(data)[name], _K(found.gains, suffix))[:2])
        assert rightmost_roots(A0, A1, 2.0, count=1, m=20)[0]['root'].real < 0


def test_the_static_start_is_stable_and_its_negation_is_not(tmp_path):
    """The search's start has a negative abscissa; with -D_c the loop is unstable."""
    from ft_formation.design.delay_roots import spectral_abscissa
    from ft_formation.design.delay_static_start import plant_loop, static_start
    _, data = _pair(tmp_path)
    loop = _loops(data)['FTC']
    found = static_start(loop, 2.0)
    assert found.abscissa < -0.1
    A0, A1 = plant_loop(loop, found.gains['D'])
    assert rightmost_roots(A0, A1, 2.0, count=1, m=30)[0]['root'].real == pytest.approx(
        found.abscissa, abs=1e-6)
    assert spectral_abscissa(*plant_loop(loop, -found.gains['D']), 2.0, 30) > 0


def test_from_scratch_with_too_small_a_bound_exit_1(tmp_path, capsys):
    """Failing case: |D_c| <= 0.01 cannot stabilise the unstable plant (0.206 at d = 2)."""
    path, _ = _pair(tmp_path, start='spectral_search', start_bound=0.01)
    assert main(['design', str(path), '--out', str(tmp_path / 'never.yaml')]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert float(out[1].split('spectral abscissa ')[1].split()[0]) > 0    # unstable start
    assert out[-1].startswith('infeasible: observer: the starting gains are not certified')
    assert not (tmp_path / 'never.yaml').exists()


@pytest.mark.parametrize('argv, key', [(['--start', 'random'], 'design.start'),
                                       ([], 'design.start_bound')])
def test_bad_start_exit_2(tmp_path, capsys, argv, key):
    path, _ = _pair(tmp_path, start_bound=-1 if not argv else None)
    assert main(['design', str(path)] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert key in err and len(err.splitlines()) == 1
