"""Tests of actuator faults, the failure distribution (seed 000 Eqs. (4)-(5)) and commands."""

import math
import warnings

from ft_formation.core.fault_commands import parse_command
from ft_formation.core.faults import (
    ActuatorFaults, Bias, ChannelFault, FailureDistribution, fault_from_spec, FaultSpecError,
    Float, LockInPlace, LossOfEffectiveness)
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.stats import binomtest


TIMES = np.linspace(0.0, 30.0, 301)

FD = {'rho_min': 0.65, 'rho_tilde': 0.8, 'rho_max': 0.9, 'serious_prob': 0.3, 'redraw_period': 1.0}


def outputs(fault, u=2.0, times=TIMES):
    """Return the fault outputs for a constant command over TIMES."""
    return [fault.apply(u, t) for t in times]


# ----------------------------------------------------------------- single faults


def test_loe_constant_and_window():
    """Scale by rho inside [start, end) only."""
    f = LossOfEffectiveness(0.5, start=2.0, end=5.0)
    assert f.apply(2.0, 1.999) == 2.0
    assert f.apply(2.0, 2.0) == 1.0           # start inclusive
    assert f.apply(2.0, 4.9) == 1.0
    assert f.apply(2.0, 5.0) == 2.0           # end exclusive
    assert not f.active(5.0) and f.active(2.0)
    assert f.kind == 'loe'


def test_loe_expression_no_warning_inside_range():
    """Evaluate an in-range rho(t) without warning."""
    f = LossOfEffectiveness('0.5 + 0.5*sin(t)')
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for t in TIMES:
            assert f.apply(1.0, t) == pytest.approx(0.5 + 0.5 * math.sin(t))


def test_loe_expression_clipped_with_one_warning():
    """Clip an out-of-range rho(t) and warn once."""
    f = LossOfEffectiveness('1.5 - t')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert f.apply(2.0, 0.0) == 2.0        # rho 1.5 -> 1
        assert f.apply(2.0, 1.0) == 1.0        # rho 0.5
        assert f.apply(2.0, 3.0) == 0.0        # rho -1.5 -> 0
        assert f.apply(2.0, 4.0) == 0.0
    assert len(caught) == 1
    assert issubclass(caught[0].category, RuntimeWarning)
    assert 'clipped' in str(caught[0].message)
    g = LossOfEffectiveness('2 + 0*t')         # a second fault warns on its own
    with pytest.warns(RuntimeWarning):
        g.apply(1.0, 0.0)


def test_loe_constant_out_of_range_rejected():
    """Reject a constant rho outside [0, 1]."""
    for bad in (1.5, -0.1, '1.5', '-0.2', float('nan'), float('inf')):
        with pytest.raises(ValueError):
            LossOfEffectiveness(bad)


def test_loe_non_finite_at_run_time():
    """Raise when rho(t) is not finite."""
    f = LossOfEffectiveness('log(t)')
    with pytest.raises(ValueError):
        f.apply(1.0, 0.0)


def test_bias():
    """Add a constant or time-varying bias in the window."""
    f = Bias(0.3, start=1.0)
    assert f.apply(1.0, 0.5) == 1.0
    assert f.apply(1.0, 1.0) == pytest.approx(1.3)
    g = Bias('0.1*t', start=0.0, end=10.0)
    assert g.apply(1.0, 5.0) == pytest.approx(1.5)
    assert g.apply(1.0, 10.0) == 1.0


def test_lock_holds_onset_value():
    """Hold the command seen at onset."""
    f = LockInPlace(start=1.0, end=3.0)
    assert f.apply(3.0, 0.5) == 3.0            # not yet active, nothing captured
    assert f.held is None
    assert f.apply(4.0, 1.0) == 4.0            # onset: captures 4
    assert f.apply(7.0, 2.0) == 4.0
    assert f.apply(-1.0, 2.9) == 4.0
    assert f.apply(7.0, 3.0) == 7.0            # window over
    assert f.held == 4.0
    assert f.to_spec()['value'] is None


def test_lock_given_value():
    """Output the given lock value; reject a time-varying one."""
    f = LockInPlace(0.25)
    assert outputs(f, 3.0) == [0.25] * len(TIMES)
    assert LockInPlace('0.5*2').apply(9.0, 0.0) == 1.0
    with pytest.raises(ValueError):
        LockInPlace('sin(t)')


def test_float_outage():
    """Output zero during the outage."""
    f = Float(start=2.0, end=4.0)
    assert f.apply(5.0, 1.0) == 5.0
    assert f.apply(5.0, 2.0) == 0.0
    assert f.apply(5.0, 4.0) == 5.0


def test_window_validation():
    """Reject bad start/end windows."""
    with pytest.raises(ValueError):
        Float(start=-1.0)
    with pytest.raises(ValueError):
        Float(start=2.0, end=2.0)
    with pytest.raises(ValueError):
        Float(start=2.0, end=1.0)
    with pytest.raises(ValueError):
        Float(start=float('nan'))
    with pytest.raises(NotImplementedError):
        ChannelFault().apply(1.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(rho=st.floats(0.0, 1.0), u=st.floats(-1e3, 1e3), t=st.floats(0.0, 100.0))
def test_loe_never_amplifies(rho, u, t):
    """Never amplify the command with rho in [0, 1]."""
    assert abs(LossOfEffectiveness(rho).apply(u, t)) <= abs(u) + 1e-12


# ---------------------------------------------------------- failure distribution


def test_failure_distribution_statistics():
    """Match mean, range and serious share of the draws."""
    f = FailureDistribution(**FD, seed=3, agent=1, channel=0)
    n = 20000
    draws = [f.draw(k) for k in range(n)]
    rho = np.array([r for _, r in draws])
    xi = np.array([x for x, _ in draws])
    assert rho.min() >= 0.65 and rho.max() <= 0.9
    assert np.all(rho[xi] < 0.8) and np.all(rho[~xi] >= 0.8)
    assert binomtest(int(xi.sum()), n, 0.3).pvalue > 1e-3
    sd = rho.std() / math.sqrt(n)
    assert abs(rho.mean() - f.expected()) < 4.0 * sd
    # each branch uniform: means at the Remark 5 midpoints (seed 000 Eq. (33))
    assert abs(rho[xi].mean() - 0.725) < 0.005
    assert abs(rho[~xi].mean() - 0.85) < 0.003


def test_expected_matches_eq5_remark5():
    """Match Eq. (5) with the Remark 5 midpoints."""
    for rho_min, exp in ((0.65, 0.8125), (0.7, 0.82)):       # notes_000 Sec. 2 table
        f = FailureDistribution(rho_min, 0.8, 0.9, 0.3, 1.0, 0, 0, 0)
        rho0 = (rho_min + 0.8) / 2
        rho_bar0 = (0.8 + 0.9) / 2
        y = 0.3
        assert f.expected() == pytest.approx(y * rho0 + (1 - y) * rho_bar0)   # Eq. (5)
        assert f.expected() == pytest.approx(exp)


def test_failure_distribution_apply_and_redraw():
    """Hold rho within a period and redraw after it."""
    f = FailureDistribution(**FD, seed=1, agent=0, channel=1, start=5.0, end=20.0)
    assert f.apply(2.0, 4.0) == 2.0
    assert f.apply(2.0, 20.0) == 2.0
    assert f.index(5.0) == 0 and f.index(6.5) == 1
    r0 = f.draw(0)[1]
    assert f.apply(2.0, 5.0) == pytest.approx(2.0 * r0)
    assert f.apply(2.0, 5.99) == pytest.approx(2.0 * r0)      # constant within a period
    assert f.effectiveness(6.0) == f.draw(1)[1]
    rhos = {f.effectiveness(5.0 + k) for k in range(15)}
    assert len(rhos) == 15


def test_failure_distribution_deterministic():
    """Reproduce draws from (seed, agent, channel, k)."""
    a = FailureDistribution(**FD, seed=9, agent=2, channel=1)
    b = FailureDistribution(**FD, seed=9, agent=2, channel=1)
    ks = [7, 3, 100, 3, 0]
    assert [a.draw(k) for k in ks] == [b.draw(k) for k in reversed(ks)][::-1]
    for other in ({'seed': 10, 'agent': 2, 'channel': 1}, {'seed': 9, 'agent': 3, 'channel': 1},
                  {'seed': 9, 'agent': 2, 'channel': 0}):
        c = FailureDistribution(**FD, **other)
        assert [c.draw(k) for k in range(20)] != [a.draw(k) for k in range(20)]


@settings(max_examples=60, deadline=None)
@given(lo=st.floats(0.01, 1.0), mid=st.floats(0.0, 1.0), hi=st.floats(0.0, 1.0),
       p=st.floats(0.0, 1.0), k=st.integers(0, 10**6))
def test_failure_distribution_in_range(lo, mid, hi, p, k):
    """Keep every draw inside [rho_min, rho_max]."""
    rho_tilde = lo + mid * (1.0 - lo)
    rho_max = rho_tilde + hi * (1.0 - rho_tilde)
    f = FailureDistribution(lo, rho_tilde, rho_max, p, 0.5, 0, 0, 0)
    xi, rho = f.draw(k)
    assert lo <= rho <= rho_max
    assert lo - 1e-12 <= f.expected() <= rho_max + 1e-12  # Eq. (5) in floating point
    if p == 0.0:
        assert not xi
    if p == 1.0:
        assert xi


@pytest.mark.parametrize('kwargs', [
    {'rho_min': 0.0}, {'rho_min': 0.85}, {'rho_max': 1.1}, {'rho_tilde': 0.95},
    {'serious_prob': -0.1}, {'serious_prob': 1.5}, {'redraw_period': 0.0},
    {'redraw_period': float('inf')}, {'rho_min': float('nan')}])
def test_failure_distribution_validation(kwargs):
    """Reject bad failure-distribution parameters."""
    with pytest.raises(ValueError):
        FailureDistribution(**{**FD, **kwargs}, seed=0, agent=0, channel=0)


def test_failure_distribution_bad_indices():
    """Reject bad seed, agent or channel indices."""
    for bad in ({'seed': -1, 'agent': 0, 'channel': 0}, {'seed': 0, 'agent': -1, 'channel': 0},
                {'seed': 0, 'agent': 0, 'channel': 0.5}):
        with pytest.raises(ValueError):
            FailureDistribution(**FD, **bad)


# ------------------------------------------------------------------ ActuatorFaults


def test_actuator_faults_order_and_channels():
    """Apply faults per channel in list order."""
    af = ActuatorFaults(3, [(0, LossOfEffectiveness(0.5)), (0, Bias(1.0)), (2, Float())])
    u = np.array([2.0, 3.0, 4.0])
    out = af.apply(u, 1.0)
    assert np.allclose(out, [2.0, 3.0, 0.0])          # 0.5*2 + 1
    assert np.array_equal(u, [2.0, 3.0, 4.0])         # input untouched
    assert out is not u
    af2 = ActuatorFaults(3, [(0, Bias(1.0)), (0, LossOfEffectiveness(0.5))])
    assert af2.apply(u, 1.0)[0] == pytest.approx(1.5)  # (2 + 1) * 0.5


def test_actuator_faults_add_replace():
    """Add and replace faults; reject misplaced ones."""
    af = ActuatorFaults(2)
    assert np.array_equal(af.apply([1.0, 2.0], 0.0), [1.0, 2.0])
    af.add(1, Float(start=1.0))
    assert np.array_equal(af.apply([1.0, 2.0], 2.0), [1.0, 0.0])
    af.replace([(0, Bias(-1.0))])
    assert np.array_equal(af.apply([1.0, 2.0], 2.0), [0.0, 2.0])
    assert len(af.faults(1)) == 0
    with pytest.raises(ValueError):
        af.add(2, Float())
    with pytest.raises(ValueError):
        af.add(0, 'float')
    with pytest.raises(ValueError):
        af.apply([1.0, 2.0, 3.0], 0.0)
    with pytest.raises(ValueError):
        ActuatorFaults(0)
    _, _, placed = fault_from_spec({'agent': 1, 'channel': 2, 'type': 'float'}, q=2)
    with pytest.raises(ValueError):
        af.add(0, placed)                              # spec said channel 2 (index 1)
    with pytest.raises(ValueError):
        ActuatorFaults(2, [(1, placed)], agent=3)      # spec said agent 1


def test_actuator_faults_spec_round_trip():
    """Rebuild an agent's faults from to_spec."""
    faults = [(0, LossOfEffectiveness('0.6 + 0.2*cos(t)', start=1.0, end=20.0)),
              (0, Bias(0.1)), (1, LockInPlace(start=3.0)), (2, Float(start=5.0, end=6.0)),
              (1, FailureDistribution(**FD, seed=4, agent=1, channel=1, start=2.0))]
    af = ActuatorFaults(3, faults, agent=1)
    specs = af.to_spec()
    rebuilt = ActuatorFaults(3, agent=1)
    for spec in specs:
        agent, channel, fault = fault_from_spec(spec, q=3)
        assert agent == 1
        rebuilt.add(channel, fault)
    assert rebuilt.to_spec() == specs
    for t in TIMES:
        u = np.array([math.sin(t), math.cos(t), 1.0])
        assert np.array_equal(af.apply(u, t), rebuilt.apply(u, t))


# ------------------------------------------------------------------ fault_from_spec


SPECS = [
    {'agent': 2, 'channel': 1, 'type': 'loe', 'value': 0.5, 'start': 12.0},
    {'agent': 1, 'channel': 3, 'type': 'loe', 'value': '0.5+0.1*sin(t)', 'end': 9.0},
    {'agent': 1, 'channel': 2, 'type': 'bias', 'value': -0.2},
    {'agent': 4, 'channel': 1, 'type': 'lock'},
    {'agent': 4, 'channel': 1, 'type': 'lock', 'value': 0.3, 'start': 1.0, 'end': 2.0},
    {'agent': 3, 'channel': 2, 'type': 'float', 'start': 4.0},
    {'agent': 5, 'channel': 3, 'type': 'failure_distribution', **FD},
    {'agent': 5, 'channel': 3, 'type': 'failure_distribution', **FD, 'seed': 8},
]


@pytest.mark.parametrize('spec', SPECS)
def test_spec_round_trip(spec):
    """Round-trip every fault type through its spec."""
    agent, channel, fault = fault_from_spec(spec, q=3, seed=2)
    assert (agent, channel) == (spec['agent'] - 1, spec['channel'] - 1)
    assert fault.kind == spec['type']
    out = fault.to_spec()
    for key, value in spec.items():
        assert out[key] == value
    agent2, channel2, again = fault_from_spec(out, q=3, seed=999)   # seed kept in spec
    assert (agent2, channel2) == (agent, channel)
    assert again.to_spec() == out
    assert outputs(again, 1.5) == outputs(fault, 1.5)


def test_spec_seed_argument_used():
    """Use the seed argument when the spec has none."""
    spec = {'agent': 1, 'channel': 1, 'type': 'failure_distribution', **FD}
    a = fault_from_spec(spec, q=1, seed=1)[2]
    b = fault_from_spec(spec, q=1, seed=2)[2]
    assert a.seed == 1 and b.seed == 2
    assert outputs(a) != outputs(b)


BASE = {'agent': 1, 'channel': 1, 'type': 'loe', 'value': 0.5}


@pytest.mark.parametrize('change, key', [
    ({'foo': 1}, 'foo'),
    ({'rho_min': 0.5}, 'rho_min'),                       # not a loe key
    ({'type': 'stuck'}, 'type'),
    ({'agent': 0}, 'agent'), ({'agent': -1}, 'agent'), ({'agent': 1.5}, 'agent'),
    ({'agent': True}, 'agent'), ({'agent': '1'}, 'agent'),
    ({'channel': 0}, 'channel'), ({'channel': 4}, 'channel'),
    ({'value': float('nan')}, 'value'), ({'value': float('inf')}, 'value'),
    ({'value': 1.5}, 'value'), ({'value': -0.5}, 'value'), ({'value': '1.5'}, 'value'),
    ({'value': 'import os'}, 'value'), ({'value': '__import__(t)'}, 'value'),
    ({'value': None}, 'value'), ({'value': [0.5]}, 'value'),
    ({'start': -1.0}, 'start'), ({'start': float('nan')}, 'start'),
    ({'start': 'soon'}, 'start'),
    ({'start': 5.0, 'end': 5.0}, 'end'), ({'start': 5.0, 'end': 4.0}, 'end'),
    ({'end': float('inf')}, 'end'),
])
def test_spec_errors(change, key):
    """Name the offending key for each bad loe spec."""
    with pytest.raises(FaultSpecError) as err:
        fault_from_spec({**BASE, **change}, q=3)
    assert err.value.key == key
    assert isinstance(err.value, ValueError)
    assert str(err.value).startswith(f'{key}:')


@pytest.mark.parametrize('missing', ['agent', 'channel', 'type', 'value'])
def test_spec_missing_keys(missing):
    """Name the missing required key."""
    spec = dict(BASE)
    del spec[missing]
    with pytest.raises(FaultSpecError) as err:
        fault_from_spec(spec, q=3)
    assert err.value.key == missing


@pytest.mark.parametrize('spec, key', [
    ({'type': 'bias'}, 'value'),
    ({'type': 'bias', 'value': float('nan')}, 'value'),
    ({'type': 'lock', 'value': 'sin(t)'}, 'value'),
    ({'type': 'float', 'value': 1.0}, 'value'),
    ({'type': 'failure_distribution', **{k: v for k, v in FD.items() if k != 'rho_max'}},
     'rho_max'),
    ({'type': 'failure_distribution', **FD, 'rho_min': 0.0}, 'rho_min'),
    ({'type': 'failure_distribution', **FD, 'rho_max': 0.7}, 'rho_min'),
    ({'type': 'failure_distribution', **FD, 'serious_prob': 2.0}, 'serious_prob'),
    ({'type': 'failure_distribution', **FD, 'redraw_period': -1.0}, 'redraw_period'),
    ({'type': 'failure_distribution', **FD, 'seed': -1}, 'seed'),
    ({'type': 'failure_distribution', **FD, 'value': 0.5}, 'value'),
])
def test_spec_errors_by_type(spec, key):
    """Name the offending key for type-specific errors."""
    with pytest.raises(FaultSpecError) as err:
        fault_from_spec({'agent': 1, 'channel': 1, **spec}, q=2)
    assert err.value.key == key


def test_spec_not_a_mapping():
    """Reject a spec that is not a mapping of strings."""
    with pytest.raises(ValueError):
        fault_from_spec([('agent', 1)], q=2)
    with pytest.raises(ValueError):
        fault_from_spec({1: 2, **BASE}, q=2)


# ------------------------------------------------------------------- parse_command


def test_parse_command_example():
    """Parse the example command and build its fault."""
    cmd = parse_command('agent=2 channel=1 type=loe value=0.5 start=12')
    assert cmd == {'agent': 2, 'channel': 1, 'type': 'loe', 'value': 0.5, 'start': 12.0}
    assert isinstance(cmd['agent'], int) and isinstance(cmd['start'], float)
    agent, channel, fault = fault_from_spec(cmd, q=2)
    assert (agent, channel) == (1, 0)
    assert fault.apply(2.0, 12.0) == 1.0


def test_parse_command_expression_and_none():
    """Keep expressions as strings and parse end=none."""
    cmd = parse_command("agent=1 channel=2 type=bias value='0.1 * sin(t)' end=none")
    assert cmd['value'] == '0.1 * sin(t)' and cmd['end'] is None
    assert parse_command('agent=1 channel=1 type=loe value=0.5+0.1*t')['value'] == '0.5+0.1*t'
    cmd = parse_command('agent=1 channel=1 type=failure_distribution rho_min=0.65 '
                        'rho_tilde=0.8 rho_max=0.9 serious_prob=0.3 redraw_period=1 seed=3')
    fault = fault_from_spec(cmd, q=1)[2]
    assert fault.seed == 3 and fault.expected() == pytest.approx(0.8125)


def test_parse_command_live_out_of_range_rejected():
    """Reject out-of-range live commands."""
    with pytest.raises(ValueError):
        fault_from_spec(parse_command('agent=1 channel=1 type=loe value=1.5'), q=1)
    with pytest.raises(ValueError):
        fault_from_spec(parse_command('agent=1 channel=1 type=loe value=nan'), q=1)


@pytest.mark.parametrize('text, token', [
    ('agent=1 channel', 'channel'),
    ('agent=1 =5', '=5'),
    ('agent=1 value=', 'value='),
    ('agent=x channel=1', 'agent=x'),
    ('agent=1 channel=1.5', 'channel=1.5'),
    ('agent=1 agent=2', 'agent=2'),
    ('1a=3', '1a=3'),
    ('agent-1=2', 'agent-1=2'),
])
def test_parse_command_errors_name_token(text, token):
    """Name the malformed token."""
    with pytest.raises(FaultSpecError) as err:
        parse_command(text)
    assert err.value.key == token
    assert token in str(err.value)


@pytest.mark.parametrize('text', ['', '   ', "agent=1 value='0.5"])
def test_parse_command_errors_whole(text):
    """Reject empty text and unbalanced quotes."""
    with pytest.raises(ValueError):
        parse_command(text)
    with pytest.raises(ValueError):
        parse_command(None)
