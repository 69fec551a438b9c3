"""
The paper's own gain integral, cut at a horizon, and the sampled team loop (seed 002).

Checks with their failing cases:

* ``open_loop_integral`` is the integral: against adaptive quadrature (1e-10), and for a
  Hurwitz, non-symmetric ``A`` its long-horizon limit is the Lyapunov solution (the
  transposed integrand ``e^(A t) Q e^(A^T t)`` fails this, and so did a single Van Loan
  step over 40 s: 4e20 for 1); it splits over time and is symmetric positive
  semi-definite (hypothesis); twice it, for the UAV's ``Q = 50 I``, is notes_002's
  table (a missing factor 2 fails it);
* ``lqr_consensus`` runs it under ``gain: {integral_horizon: T}``, and refuses a bad
  ``gain`` with one line naming the key;
* ``team_spectrum.sampled_radius`` predicts the engine: the horizon below 1 runs to the
  end, the one above stops. A sampled model that used the agent's CURRENT state with
  the neighbours' one-period-old samples (not the engine's pairing at the sample's
  stamp) puts the 2 s horizon at 0.9986, stable, while the run diverges at 4.7 s;
* ``pick`` chooses the stable horizon with the fastest slowest pole, and the first
  unstable one;
* the report's section says what the scan found, from the numbers.
"""

from pathlib import Path
import warnings

from ft_formation.core.controllers.lqr_consensus import open_loop_integral
from ft_formation.core.engine import simulate, with_duration
from ft_formation.core.errors import ConfigError
from ft_formation.core.scenario import load_scenario
from ft_formation.studies.li2025 import integral_gain
from ft_formation.studies.li2025.metrics import fault_free
from ft_formation.studies.li2025.scenarios_source import chain_model, scenario_text
from ft_formation.studies.li2025.team_spectrum import sampled_radius, slowest_poles
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import yaml

STUDY = Path(__file__).resolve().parents[1] / 'ft_formation/studies/li2025/scenarios'


def test_the_integral_against_quadrature_and_the_lyapunov_limit():
    A, _ = chain_model(4, 3)
    Q = 50.0 * np.eye(12)

    def integrand(t):
        return scipy.linalg.expm(A.T * t) @ Q @ scipy.linalg.expm(A * t)
    ref, _ = scipy.integrate.quad_vec(integrand, 0.0, 2.0, epsrel=1e-13)
    assert np.abs(open_loop_integral(A, Q, 2.0) - ref).max() <= 1e-10 * np.abs(ref).max()
    H = np.array([[-1.0, 3.0], [0.0, -2.0]])         # Hurwitz, not symmetric
    Qh = np.array([[2.0, 0.5], [0.5, 1.0]])
    limit = scipy.linalg.solve_continuous_lyapunov(H.T, -Qh)      # H^T X + X H = -Q
    assert np.allclose(open_loop_integral(H, Qh, 40.0), limit, atol=1e-10)
    transposed = scipy.linalg.solve_continuous_lyapunov(H, -Qh)
    assert not np.allclose(transposed, limit, atol=1e-3)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), t1=st.floats(0.01, 4.0),
       t2=st.floats(0.01, 4.0))
def test_the_integral_splits_over_time_and_is_positive(seed, n, t1, t2):
    """X(t1 + t2) = X(t1) + e^(A^T t1) X(t2) e^(A t1); X symmetric, PSD (random A, Q)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    L = rng.normal(size=(n, n))
    Q = L @ L.T
    phi = scipy.linalg.expm(A * t1)
    whole = open_loop_integral(A, Q, t1 + t2)
    parts = open_loop_integral(A, Q, t1) + phi.T @ open_loop_integral(A, Q, t2) @ phi
    assert np.allclose(whole, parts, rtol=1e-8, atol=1e-9 * np.abs(parts).max())
    assert np.allclose(whole, whole.T)
    assert np.linalg.eigvalsh(whole).min() >= -1e-9 * np.abs(whole).max()


@pytest.mark.parametrize('T, norm', [(1.0, 515.0), (5.0, 1.28e5), (10.0, 8.74e6),
                                     (20.0, 9.36e8)])
def test_twice_the_uav_integral_is_the_notes_table(T, norm):
    A, _ = chain_model(4, 3)
    P = open_loop_integral(A, 50.0 * np.eye(12), T)
    assert np.linalg.norm(2.0 * P) == pytest.approx(norm, rel=0.005)
    assert np.linalg.norm(P) != pytest.approx(norm, rel=0.3)


def test_the_law_runs_the_cut_integral(tmp_path):
    path = tmp_path / 'cut.yaml'
    path.write_text(scenario_text('weak_s1_proposed', 1.5))
    config = load_scenario(path).agent_type(1).controller
    A, B = chain_model(4, 3)
    P = open_loop_integral(A, 50.0 * np.eye(12), 1.5)
    assert np.allclose(config.K, B.T @ P / 40.0, rtol=1e-12)
    assert config.check['gain'] == "the paper's open-loop integral cut at 1.5 s"
    riccati = load_scenario(STUDY / 'weak_s1_proposed.yaml').agent_type(1).controller
    assert riccati.check['gain'].startswith('Riccati')
    assert not np.allclose(riccati.K, config.K, rtol=0.1)


@pytest.mark.parametrize('gain, words', [
    ('lqr', "must be 'riccati' or {integral_horizon: T}"),
    ({'integral_horizon': 0}, '> 0'),
    ({'integral_horizon': -2}, '> 0'),
    ({'integral_horizon': 'soon'}, 'expected a number'),
    ({'horizon': 1.0}, 'horizon'),
    ({'integral_horizon': 1e5}, 'not stable with the integral cut at 100000 s'),
    ({'integral_horizon': 1e300}, 'overflows'),
    ([1.0], "must be 'riccati'")])
def test_a_bad_gain_is_one_line_naming_the_key(tmp_path, gain, words):
    data = yaml.safe_load((STUDY / 'weak_s1_proposed.yaml').read_text())
    data['agents']['types']['usv']['controller']['gain'] = gain
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    text = str(info.value)
    assert 'usv.controller.gain' in text and words in text and '\n' not in text, text


def _stopped(path: Path, duration: float) -> float | None:
    scenario = with_duration(fault_free(load_scenario(path)), duration)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        trace = simulate(scenario)
    t_end = float(np.asarray(trace.t)[-1])
    return None if t_end >= duration - scenario.dt / 2 else t_end


def test_the_sampled_radius_predicts_the_engine(tmp_path):
    stable = tmp_path / 'stable.yaml'
    stable.write_text(scenario_text('weak_s1_proposed', 1.75))
    unstable = tmp_path / 'unstable.yaml'
    unstable.write_text(scenario_text('weak_s1_proposed', 2.0))
    r_stable, r_unstable = (sampled_radius(load_scenario(p)) for p in (stable, unstable))
    assert 0.99 < r_stable < 1.0 < r_unstable < 1.1, (r_stable, r_unstable)
    assert _stopped(stable, 8.0) is None
    stop = _stopped(unstable, 8.0)
    assert stop is not None and 3.0 < stop < 6.0, stop
    # the continuous loop is stable at both: only the sampled model sees the difference
    assert all(slowest_poles(load_scenario(p), 1)[0].real < 0 for p in (stable, unstable))
    assert sampled_radius(load_scenario(STUDY / 'weak_s1_proposed.yaml')) < 1.0


def _row(T, pole, radius):
    return {'T': T, 'slowest': complex(pole, 0.1), 'radius': radius}


def test_pick_takes_the_fastest_stable_and_the_first_unstable():
    rows = [_row(0.5, -0.01, 0.9), _row(1.0, -0.05, 0.95), _row(1.5, -0.04, 0.99),
            _row(2.0, -0.08, 1.2), _row(3.0, -0.02, 3.0)]
    best, unstable = integral_gain.pick(rows)
    assert best['T'] == 1.0 and unstable['T'] == 2.0
    assert integral_gain.pick([_row(2.0, -0.08, 1.2)]) == (None, rows[3])
    assert integral_gain.pick(rows[:3])[1] is None


def test_the_section_says_what_the_scan_found(tmp_path):
    scenario = with_duration(load_scenario(STUDY / 'weak_s1_proposed.yaml'), 6.0)
    numbers = {'settling': None, 'final_pos': 3.0, 'iae': 10.0}
    text = '\n'.join(integral_gain.section_lines('weak_s1_proposed', scenario, numbers,
                                                 tmp_path, progress=lambda line: None))
    assert '| integral to 1 s | 515 |' in text
    assert 'T = 1.75 s gives the fastest slowest pole (-0.126)' in text
    assert 'No horizon of the scan is faster than the Riccati gain' in text
    assert 'From T = 2 s on the gain no longer runs at 100 Hz' in text
    assert '| integral to 2 s (first unstable horizon) | not settled | - | - | 4.6' in text
    assert (tmp_path / 'integral_gain' / 'weak_s1_proposed_integral_1.75s.yaml').exists()


_GAIN_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
    st.text(max_size=12), st.lists(st.floats(0, 3), max_size=3),
    st.fixed_dictionaries({'integral_horizon': st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 10**6),
        st.text(max_size=6))}),
    st.dictionaries(st.text(max_size=8), st.floats(0, 3), max_size=2))


@settings(max_examples=25, deadline=None)
@given(gain=_GAIN_VALUES)
def test_fuzzed_gain_loads_or_is_one_line(tmp_path_factory, gain):
    """Any ``gain`` value: the scenario loads, or one ConfigError naming ``gain``."""
    data = yaml.safe_load((STUDY / 'redundant_s1_proposed.yaml').read_text())
    data['agents']['types']['usv']['controller']['gain'] = gain
    path = tmp_path_factory.mktemp('fuzz') / 'gain.yaml'
    path.write_text(yaml.safe_dump(data))
    try:
        config = load_scenario(path).agent_type(4).controller
    except ConfigError as err:
        assert 'usv.controller.gain' in str(err) and '\n' not in str(err), str(err)
    else:
        assert np.all(np.isfinite(config.K))
