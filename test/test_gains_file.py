"""Tests of the gains-file format (``core/gains_file.py``): version 2 and the two before it."""

from pathlib import Path

from ft_formation.core.errors import ConfigError
from ft_formation.core.gains_file import GainsFile, read_gains_file, write_gains_file
from ft_formation.core.scenario import load_scenario
import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
EXAMPLE1 = REPO / 'ft_formation/studies/yu2024/scenarios/example1.yaml'
#: The committed gains files (params/ and the studies'), all in the version-2 format.
COMMITTED = sorted([*(REPO / 'params' / 'gains').glob('*.yaml'),
                    *(REPO / 'ft_formation' / 'studies').glob('*/scenarios/gains/*.yaml')])


def _old_v1(path, K1s, K2s, scenario='seed000_example3', method='seed000_theorem3',
            design=None):
    """Write a version-1 file as ``write_gains`` of the previous release did."""
    doc = {'kind': 'ft_formation/gains', 'version': 1, 'scenario': scenario,
           'method': method,
           'modes': [{'mode': m + 1, 'K1': np.asarray(k1, float).tolist(),
                      'K2': np.asarray(k2, float).tolist()}
                     for m, (k1, k2) in enumerate(zip(K1s, K2s))],
           'design': design or {}}
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False, width=99))


def _same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _random(rng, *shape):
    # Full-precision doubles over many magnitudes, with a negative zero: a YAML round
    # trip that lost a bit would show.
    mat = rng.standard_normal(shape) * 10.0 ** rng.integers(-12, 12, size=shape)
    mat.flat[0] = -0.0
    return mat


# ------------------------------------------------------------------ the old formats
def test_reads_version_1_as_before(tmp_path):
    """Version 1: per-mode K1, K2, the record under design, provenance, no kind."""
    k1 = [np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]])]
    k2 = [np.array([[0.1, 0.2]]), np.array([[0.3, 0.4]])]
    _old_v1(tmp_path / 'g.yaml', k1, k2, design={'gamma': 1.5})
    found = read_gains_file(tmp_path / 'g.yaml', accept=('delayed_consensus_tracker',))
    assert found.kind is None and found.version == 'ft_formation/gains v1'
    assert all(np.array_equal(a, b) for a, b in zip(found.per_mode('K1'), k1))
    assert all(np.array_equal(a, b) for a, b in zip(found.per_mode('K2'), k2))
    assert found.meta == {'gamma': 1.5} and found.gains == {}
    assert (found.scenario, found.method) == ('seed000_example3', 'seed000_theorem3')
    for text, match in (('kind: something_else\n', 'not a gains file'),
                        ('kind: ft_formation/gains\nversion: 7\n', 'unsupported gains file'),
                        ('kind: ft_formation/gains\nversion: 1\nmodes: []\n', '^modes: '),
                        ('kind: ft_formation/gains\nversion: 1\nmodes: [{mode: 2}]\n',
                         r'^modes\[1\]: entries must be in mode order'),
                        ('kind: ft_formation/gains\nversion: 1\n'
                         'modes: [{mode: 1, K1: [[1, .nan]], K2: [[1]]}]\n',
                         r'^modes\[1\]\.K1: must be a finite matrix')):
        (tmp_path / 'bad.yaml').write_text(text)
        with pytest.raises(ValueError, match=match):
            read_gains_file(tmp_path / 'bad.yaml')


def test_reads_seed004_v1_as_before(tmp_path):
    """seed004-gains-v1: top-level Kx .. J1 and meta; bad content names the key."""
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump({'format': 'ft_formation/seed004-gains-v1',
                                    'Kx': [[1.0, 2.0]], 'Xi': np.eye(2).tolist(),
                                    'meta': {'who': 'test'}}))
    found = read_gains_file(path, accept=('output_coupled_adaptive',))
    assert set(found.gains) == {'Kx', 'Xi'} and np.array_equal(found.gains['Xi'], np.eye(2))
    assert found.meta == {'who': 'test'} == found.record and found.kind is None
    assert found.version == 'ft_formation/seed004-gains-v1' and found.modes == ()
    for text, match in (('format: other\n', '^format'),
                        ('format: ft_formation/seed004-gains-v1\nKx: [[1, .nan]]\n', '^Kx'),
                        ('format: ft_formation/seed004-gains-v1\nKx: [[1], [1, 2]]\n', '^Kx'),
                        ('format: ft_formation/seed004-gains-v1\nKx: [[1]]\nK: 1\n', '^K:'),
                        ('format: ft_formation/seed004-gains-v1\nmeta: {}\n', '^no gains'),
                        ('format: ft_formation/seed004-gains-v1\nKx: [[1]]\nmeta: 3\n',
                         '^meta')):
        path.write_text(text)
        with pytest.raises(ValueError, match=match):
            read_gains_file(path)


@pytest.mark.parametrize('path', COMMITTED, ids=[p.name for p in COMMITTED])
def test_committed_files_read(path):
    """The committed files are version 2 with the kind of what reads them, and read."""
    found = read_gains_file(path)
    assert found.version == 'ft_formation/gains v2' and found.gains
    assert found.kind in ('uio', 'output_coupled_constant', 'output_coupled_adaptive')
    assert found.method and found.record == {**found.meta, 'scenario': found.scenario,
                                             'method': found.method}


# ------------------------------------------------------------------ version 2
def test_version_2_round_trip(tmp_path):
    """Named and per-mode matrices, kind, provenance and meta read back."""
    path = tmp_path / 'sub' / 'g.yaml'
    write_gains_file(path, 'output_coupled_constant', gains={'Kx': [[1.0, 2.0]], 'Kg': 3.0},
                     scenario='demo', method='output_coupled_verified', meta={'gamma': 0.5})
    doc = yaml.safe_load(path.read_text())
    assert [doc[k] for k in ('format', 'version', 'kind')] == ['ft_formation/gains', 2,
                                                               'output_coupled_constant']
    found = read_gains_file(path, accept=('output_coupled_constant',))
    assert isinstance(found, GainsFile) and found.version == 'ft_formation/gains v2'
    assert (found.kind, found.scenario, found.method, found.meta, found.modes) == (
        'output_coupled_constant', 'demo', 'output_coupled_verified', {'gamma': 0.5}, ())
    assert np.array_equal(found.gains['Kg'], [[3.0]]) and found.gains['Kx'].shape == (1, 2)
    assert found.record == {'scenario': 'demo', 'method': 'output_coupled_verified',
                            'gamma': 0.5}
    with pytest.raises(ValueError, match='^modes: the file has no per-mode gains'):
        found.per_mode('K1')
    write_gains_file(path, 'delayed_consensus_tracker',
                     modes=[{'K1': [[1.0]], 'K2': [[2.0]]}, {'K1': [[3.0]], 'K2': [[4.0]]}])
    found = read_gains_file(path)
    assert [k.item() for k in found.per_mode('K2')] == [2.0, 4.0] and found.meta == {}
    assert found.scenario is None and found.record == {}
    with pytest.raises(ValueError, match=r'^modes\[1\]: no Kx'):
        found.per_mode('Kx')


@pytest.mark.parametrize('path', COMMITTED, ids=[p.name for p in COMMITTED])
def test_version_2_from_committed_file_is_bit_for_bit(tmp_path, path):
    """A committed file written again as version 2 has the same numbers."""
    old = read_gains_file(path)
    write_gains_file(tmp_path / 'v2.yaml', 'output_coupled_constant', gains=old.gains,
                     scenario=old.scenario, method=old.method, meta=old.meta)
    new = read_gains_file(tmp_path / 'v2.yaml')
    assert new.gains.keys() == old.gains.keys()
    assert all(_same_bits(new.gains[k], old.gains[k]) for k in old.gains)
    assert new.meta == old.meta and new.record == old.record


def test_version_2_from_version_1_is_bit_for_bit(tmp_path):
    """Per-mode gains of a version-1 file rewritten as version 2: the same bits."""
    rng = np.random.default_rng(4)
    k1 = [_random(rng, 3, 6) for _ in range(3)]
    k2 = [_random(rng, 3, 6) for _ in range(3)]
    _old_v1(tmp_path / 'v1.yaml', k1, k2, design={'gamma': 10.5})
    old = read_gains_file(tmp_path / 'v1.yaml')
    assert all(_same_bits(a, b) for a, b in zip(old.per_mode('K1') + old.per_mode('K2'),
                                                k1 + k2))
    write_gains_file(tmp_path / 'v2.yaml', 'delayed_consensus_tracker', modes=old.modes,
                     scenario=old.scenario, method=old.method, meta=old.meta)
    new = read_gains_file(tmp_path / 'v2.yaml')
    for name in ('K1', 'K2'):
        assert all(_same_bits(a, b) for a, b in zip(new.per_mode(name), old.per_mode(name)))
    assert (new.scenario, new.method, new.meta) == (old.scenario, old.method, old.meta)


def test_wrong_kind_is_a_clear_error(tmp_path):
    """A file for another method: the reader that checks kind says whose gains they are."""
    path = tmp_path / 'uio.yaml'
    write_gains_file(path, 'uio', gains={'H': np.eye(2), 'J1': np.eye(2)})
    with pytest.raises(ValueError, match=r"^kind: the gains are for 'uio', not for "
                                         r"'delayed_consensus_tracker'$"):
        read_gains_file(path, accept=('delayed_consensus_tracker',))
    assert read_gains_file(path).kind == 'uio'          # a reader that takes any kind
    data = yaml.safe_load(EXAMPLE1.read_text())
    data['controller']['gains'] = {'file': str(path)}
    (tmp_path / 'scn.yaml').write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_scenario(tmp_path / 'scn.yaml')
    assert err.value.key == 'controller.gains.file' and "gains are for 'uio'" in str(err.value)
    assert '\n' not in str(err.value)


@pytest.mark.parametrize('text,match', [
    ('format: ft_formation/gains\nversion: 2\nkind: [unclosed\n', '^invalid YAML: '),
    ('- 1\n- 2\n', '^format: not a gains file'),
    ('format: ft_formation/gains\nversion: 3\nkind: uio\ngains: {H: [[1]]}\n', '^version: '),
    ('format: ft_formation/gains\nversion: 2\ngains: {H: [[1]]}\n', '^kind: '),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\n', '^gains: give named'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1]]}\n'
     'modes: [{mode: 1, H: [[1]]}]\n', '^gains: give named'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1]]}\nK1: 3\n',
     '^K1: unknown key'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1, x]]}\n',
     r'^gains\.H: entries must be numbers'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1], [1, 2]]}\n',
     r'^gains\.H: rows of different lengths'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {1: [[1]]}\n',
     r'^gains\.1: a matrix name'),
    ('format: ft_formation/gains\nversion: 2\nkind: t\nmodes: [{mode: 2, K1: [[1]]}]\n',
     r'^modes\[1\]: entries must be in mode order'),
    ('format: ft_formation/gains\nversion: 2\nkind: t\nmodes: [{mode: 1}]\n',
     r'^modes\[1\]: no matrices'),
    ('format: ft_formation/gains\nversion: 2\nkind: t\nmodes: [{mode: 1, K1: 2}]\n',
     r'^modes\[1\]\.K1: must be a matrix'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1]]}\nmeta: 3\n',
     '^meta: must be a mapping'),
    ('format: ft_formation/gains\nversion: 2\nkind: uio\ngains: {H: [[1]]}\nmethod: 3\n',
     '^method: must be a string')])
def test_malformed_file_is_a_one_line_error(tmp_path, text, match):
    """Every malformed file: one ValueError line, starting with the key."""
    (tmp_path / 'bad.yaml').write_text(text)
    with pytest.raises(ValueError, match=match) as err:
        read_gains_file(tmp_path / 'bad.yaml')
    assert '\n' not in str(err.value)


def test_writer_rejects_bad_input(tmp_path):
    """No kind, both or neither of gains and modes, bad names or matrices: no file."""
    path = tmp_path / 'g.yaml'
    for kwargs, match in (
            ({'kind': '', 'gains': {'H': [[1.0]]}}, '^kind: '),
            ({'kind': 'uio'}, '^gains: give named'),
            ({'kind': 'uio', 'gains': {'H': [[1.0]]}, 'modes': [{'H': [[1.0]]}]},
             '^gains: give named'),
            ({'kind': 'uio', 'gains': {}}, '^gains: at least one matrix'),
            ({'kind': 'uio', 'gains': {'mode': [[1.0]]}}, r'^gains\.mode: a matrix name'),
            ({'kind': 'uio', 'gains': {'H': [[np.inf]]}}, r'^gains\.H: entries must be '
                                                          'finite'),
            ({'kind': 't', 'modes': []}, '^modes: must be a non-empty list'),
            ({'kind': 't', 'modes': [{'K1': [[1.0]]}, {}]}, r'^modes\[2\]: at least one'),
            ({'kind': 'uio', 'gains': {'H': [[1.0]]}, 'meta': 3}, '^meta: ')):
        with pytest.raises(ValueError, match=match):
            write_gains_file(path, **kwargs)
    assert not path.exists()


def test_old_design_method_names_in_gains_files_still_load(tmp_path):
    """A version-1 file that records ``method: seed000_theorem3`` loads and resolves."""
    import warnings
    from ft_formation.design import registry
    sc = load_scenario(EXAMPLE1)
    _old_v1(tmp_path / 'g.yaml', [np.array(sc.controller.K1[0])],
            [np.array(sc.controller.K2[0])], design={'gamma': 12.5})
    data = yaml.safe_load(EXAMPLE1.read_text())
    data['controller']['gains'] = {'file': 'g.yaml'}
    (tmp_path / 'scn.yaml').write_text(yaml.safe_dump(data))
    loaded = load_scenario(tmp_path / 'scn.yaml')
    assert loaded.controller.gains_file['method'] == 'seed000_theorem3'
    assert loaded.controller.gains_file['design'] == {'gamma': 12.5}
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', FutureWarning)
        method = registry.lookup(loaded.controller.gains_file['method'])
    assert method.name == 'delayed_consensus_hinf_uncertain_faults'
