"""
Fuzz the scenario loader (issue 13, item 10): valid, or one ``ConfigError`` line, nothing else.

Every mutation of every scenario file is either a valid scenario or the package's one-line
``ConfigError``, never another exception. A mutation replaces one node of a file's YAML
tree (a mapping value, a list entry, or a whole section) by a value of another kind, a bad
number, or removes it. The number of cases run is printed (``-s`` shows it) and asserted.
"""

import copy
from pathlib import Path
import warnings

from ft_formation.core.errors import ConfigError
from ft_formation.core.scenario import scenario_from_dict
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
FILES = sorted([*(REPO / 'params').glob('*.yaml'),
                *(REPO / 'ft_formation' / 'studies').glob('*/scenarios/*.yaml')])
DATA = {path: yaml.safe_load(path.read_text()) for path in FILES}
#: Replacement values: other kinds, bad numbers, odd strings and shapes.
JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 1e-308, 1e154, 2 ** 63]),
    st.sampled_from(['', 'nan', 'inf', '-1', '1e400', 'x', 't', 'sin(t', '__import__("os")',
                     '1/0', 'sqrt(-1)', 'log(0)', 'cos(t)*1e308', '[1, 2]']),
    st.lists(st.floats(-1e3, 1e3), max_size=3),
    st.lists(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=3), max_size=3),
    st.just({}), st.just({'type': 'bogus'}), st.just([[]]))
CASES = {'run': 0, 'valid': 0, 'refused': 0}


def _paths(node, prefix=()):
    """Yield the path of every node below ``node`` (mapping keys and list positions)."""
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


PATHS = {path: list(_paths(DATA[path])) for path in FILES}


@st.composite
def mutations(draw):
    """Return ``(file, mutated data, description)``."""
    path = draw(st.sampled_from(FILES))
    where = draw(st.sampled_from(PATHS[path]))
    data = copy.deepcopy(DATA[path])
    parent = data
    for key in where[:-1]:
        parent = parent[key]
    if draw(st.booleans()) and isinstance(parent, dict):
        del parent[where[-1]]
        what = 'removed'
    else:
        value = draw(JUNK)
        parent[where[-1]] = value
        what = f'= {value!r}'
    return path, data, f'{path.name}: {".".join(map(str, where))} {what}'


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_every_mutation_is_valid_or_one_config_error(case):
    path, data, what = case
    CASES['run'] += 1
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            scenario_from_dict(data, str(path))
    except ConfigError as exc:
        text = str(exc)
        assert '\n' not in text and text.startswith(str(path)), (what, text)
        CASES['refused'] += 1
    except Exception as exc:  # noqa: BLE001 - what the fuzzer is for
        pytest.fail(f'{what}: {type(exc).__name__}: {exc}')
    else:
        CASES['valid'] += 1


@pytest.mark.parametrize('value', [1e308, 1e200, -1e308])
def test_huge_interaction_weights_are_one_config_error(value):
    """The case the fuzzer found: a weight too large to square broke the bound check."""
    path = REPO / 'ft_formation/studies/liu2018/scenarios/case2_printed.yaml'
    data = copy.deepcopy(DATA[path])
    data['interaction']['weights'][0][1] = value
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        with pytest.raises(ConfigError, match='interaction'):
            scenario_from_dict(data, str(path))


@pytest.mark.parametrize('duration', [1e308, 144002.0, 4.1e4])
def test_a_run_too_long_to_allocate_is_one_config_error(duration):
    """The other cases the fuzzer found: OverflowError at 1e308, minutes of checks at 1e5."""
    path = REPO / 'params' / 'default.yaml'
    data = dict(copy.deepcopy(DATA[path]), duration=duration)     # 50 Hz
    with pytest.raises(ConfigError, match='^.*default.yaml: duration: .* control periods'):
        scenario_from_dict(data, str(path))


def test_the_fuzzer_ran_its_cases():
    """Report and check the number of cases the loader fuzzer ran (runs after it)."""
    print(f'scenario fuzzer: {CASES}')
    assert CASES['run'] >= 400 and CASES['refused'] > 100 and CASES['valid'] > 0
