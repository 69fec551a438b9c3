"""Tests of ft_formation.core.switching (seed 000, Eqs. (1), (28)-(29))."""

import math

from ft_formation.core.switching import (
    Deterministic, Exponential, FixedSchedule, Markov, SemiMarkov, SojournRates,
    SwitchingPath, Uniform, Weibull,
)
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy import integrate, stats


# seed 000, Example 2: bounds on lambda_ab(h), modes 1..3 -> rows/cols 0..2.
EX2_LOW = np.array([[0.0, 0.1, 0.1], [0.4, 0.0, 0.6], [1.06, 1.2, 0.0]])
EX2_HIGH = np.array([[0.0, 0.65, 0.9], [1.2, 0.0, 1.41], [2.2, 2.2, 0.0]])

P_KS = 1e-3          # minimum p-value of a goodness-of-fit test at a fixed seed
Z_BOUND = 4.5        # half-width of binomial/normal confidence bounds, in std devs


def _sojourns_by_mode(path, n_modes):
    """Return the completed sojourn durations of each mode."""
    durations = path.sojourns()
    left = path.modes[:-1]
    return [durations[left == a] for a in range(n_modes)]


def _jump_counts(path, n_modes):
    """Return the (s, s) matrix of observed transitions a -> b."""
    counts = np.zeros((n_modes, n_modes), dtype=int)
    np.add.at(counts, (path.modes[:-1], path.modes[1:]), 1)
    return counts


def _chi2_pvalue(observed, probs):
    """Return the chi-square p-value of counts against probabilities (zeros dropped)."""
    probs = np.asarray(probs, dtype=float)
    keep = probs > 0
    assert observed[~keep].sum() == 0, 'a zero-probability transition was observed'
    if keep.sum() < 2:
        return 1.0
    expected = probs[keep] / probs[keep].sum() * observed[keep].sum()
    return stats.chisquare(observed[keep], expected).pvalue


def _ramp_cumulative_hazard(lo, hi, h_ref, h):
    """Closed-form int_0^h of Lambda(u) = lo + (hi - lo) min(u / h_ref, 1) du."""
    h = np.asarray(h, dtype=float)
    inside = np.minimum(h, h_ref)
    return lo * inside + (hi - lo) * inside ** 2 / (2 * h_ref) + hi * np.maximum(h - h_ref, 0)


# ----------------------------------------------------------------------- sojourn laws
def test_sojourn_law_moments_and_cdfs():
    """Check means and CDFs of the sojourn laws."""
    assert Exponential(2.0).mean() == pytest.approx(0.5)
    assert Exponential(2.0).cdf(0.5) == pytest.approx(1 - math.exp(-1))
    assert Weibull(2.0, 3.0).mean() == pytest.approx(3.0 * math.gamma(1.5))
    assert Weibull(2.0, 3.0).cdf(3.0) == pytest.approx(1 - math.exp(-1))
    assert Uniform(1.0, 3.0).mean() == pytest.approx(2.0)
    np.testing.assert_allclose(Uniform(1.0, 3.0).cdf([0.5, 2.0, 4.0]), [0, 0.5, 1])
    d = Deterministic(0.7)
    assert d.mean() == 0.7
    np.testing.assert_array_equal(d.cdf([0.6, 0.7, 0.8]), [0, 1, 1])
    assert d.sample(np.random.default_rng(0)) == 0.7
    for law in (Exponential(1.0), Weibull(1.5, 1.0), Uniform(0.0, 1.0), d):
        assert isinstance(law.cdf(0.3), np.ndarray)
        assert isinstance(law.sample(np.random.default_rng(1)), float)
        assert type(law).__name__ in repr(law)


@pytest.mark.parametrize('law', [Exponential(1.3), Weibull(0.7, 2.0), Uniform(0.2, 1.1)])
def test_sojourn_law_samples_follow_cdf(law):
    """Check direct samples of a law against its CDF (KS)."""
    rng = np.random.default_rng(7)
    draws = [law.sample(rng) for _ in range(2000)]
    assert stats.kstest(draws, law.cdf).pvalue > P_KS


@pytest.mark.parametrize('make, message', [
    (lambda: Exponential(0.0), 'exponential rate must be > 0'),
    (lambda: Exponential(float('nan')), 'exponential rate must be finite'),
    (lambda: Exponential('x'), 'exponential rate must be a number'),
    (lambda: Weibull(-1.0, 1.0), 'weibull shape must be > 0'),
    (lambda: Weibull(1.0, 0.0), 'weibull scale must be > 0'),
    (lambda: Uniform(-0.1, 1.0), 'uniform low must be >= 0'),
    (lambda: Uniform(1.0, 1.0), 'uniform high must be > low'),
    (lambda: Deterministic(0.0), 'deterministic sojourn must be > 0'),
    (lambda: Deterministic(True), 'must be a number'),
])
def test_sojourn_law_validation(make, message):
    """Check every sojourn-law validation error."""
    with pytest.raises(ValueError, match=message):
        make()


# -------------------------------------------------------------------------- SemiMarkov
JUMP = np.array([[0.0, 0.3, 0.7], [0.5, 0.0, 0.5], [0.8, 0.2, 0.0]])
LAWS = [Exponential(2.0), Weibull(2.0, 0.5), Uniform(0.1, 0.4)]


@pytest.fixture(scope='module')
def semi_markov_path():
    """Return one long path of the three-mode semi-Markov law."""
    law = SemiMarkov(JUMP, LAWS)
    return law.sample_path(4000.0, np.random.default_rng(2024))


def test_semi_markov_sojourns_follow_their_laws(semi_markov_path):
    """Check per-mode sojourns of a semi-Markov path against their laws (KS)."""
    for a, durations in enumerate(_sojourns_by_mode(semi_markov_path, 3)):
        assert durations.size > 1500
        assert stats.kstest(durations, LAWS[a].cdf).pvalue > P_KS, f'mode {a + 1}'


def test_semi_markov_jumps_follow_embedded_chain(semi_markov_path):
    """Check jump frequencies against the embedded chain (chi-square)."""
    counts = _jump_counts(semi_markov_path, 3)
    assert np.all(np.diag(counts) == 0)
    for a in range(3):
        assert _chi2_pvalue(counts[a], JUMP[a]) > P_KS, f'mode {a + 1}'


def test_semi_markov_deterministic_sojourns():
    """Check an alternating path with fixed sojourns."""
    law = SemiMarkov([[0, 1], [1, 0]], [Deterministic(0.5), Deterministic(1.5)])
    path = law.sample_path(10.0, np.random.default_rng(0), initial=1)
    np.testing.assert_allclose(path.times, [0, 1.5, 2, 3.5, 4, 5.5, 6, 7.5, 8, 9.5, 10])
    np.testing.assert_array_equal(path.modes, [1, 0] * 5 + [1])
    assert path.t_end == 10.0
    assert path.mode_at(1.49) == 1 and path.mode_at(1.5) == 0


class _ZeroFirst:
    """Sojourn law returning 0 on its first call, then 1."""

    def __init__(self):
        self.calls = 0

    def sample(self, rng):
        """Return 0 on the first call and 1 afterwards."""
        self.calls += 1
        return 0.0 if self.calls == 1 else 1.0


def test_zero_length_sojourn_is_invisible():
    """Check a zero-length sojourn leaves no instant."""
    law = SemiMarkov([[0, 1], [1, 0]], [_ZeroFirst(), Deterministic(2.0)])
    path = law.sample_path(4.5, np.random.default_rng(0))
    # Mode 1 is left at once, so mode 2 holds from t = 0.
    np.testing.assert_allclose(path.times, [0.0, 2.0, 3.0])
    np.testing.assert_array_equal(path.modes, [1, 0, 1])


@pytest.mark.parametrize('jump, laws, message', [
    ([[0, 1]], LAWS[:2], r'non-empty square matrix, got shape \(1, 2\)'),
    ([[0.0]], LAWS[:1], 'at least 2 modes'),
    ([[0, 1.2, -0.2], [0.5, 0, 0.5], [1, 0, 0]], LAWS, r'negative entry at \(1, 3\)'),
    ([[0.5, 0.5], [1, 0]], LAWS[:2], r'diagonal must be zero \(mode 1 jumps to itself\)'),
    ([[0, 1], [0.9, 0]], LAWS[:2], 'jump matrix row 2 sums to 0.9, must be 1'),
    ([[0, 1], [np.nan, 0]], LAWS[:2], r'non-finite entry at \(2, 1\)'),
    ([[0, 1], [1, 0]], LAWS, 'need one sojourn law per mode: 2 modes, got 3'),
    ([[0, 1], [1, 0]], [LAWS[0], 3.0], 'sojourn law of mode 2 has no sample'),
])
def test_semi_markov_validation(jump, laws, message):
    """Check every SemiMarkov validation error."""
    with pytest.raises(ValueError, match=message):
        SemiMarkov(jump, laws)


def test_sample_path_argument_validation():
    """Check t_end, initial and rng validation."""
    law = SemiMarkov(JUMP, LAWS)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match='t_end must be >= 0'):
        law.sample_path(-1.0, rng)
    with pytest.raises(ValueError, match='t_end must be finite'):
        law.sample_path(float('inf'), rng)
    with pytest.raises(ValueError, match=r'initial mode index 3 \(mode 4\) is not a mode 1..3'):
        law.sample_path(1.0, rng, initial=3)
    with pytest.raises(ValueError, match='initial mode must be an integer'):
        law.sample_path(1.0, rng, initial=1.0)
    with pytest.raises(TypeError, match='numpy.random.Generator'):
        law.sample_path(1.0, 42)


def test_bad_sojourn_sample_is_reported():
    """Check a negative sampled sojourn is reported."""
    class Negative:
        def sample(self, rng):
            """Return 0 on the first call and 1 afterwards."""
            return -1.0

    law = SemiMarkov([[0, 1], [1, 0]], [Negative(), Negative()])
    with pytest.raises(ValueError, match='sojourn law of mode 1 returned -1.0'):
        law.sample_path(1.0, np.random.default_rng(0))


# ------------------------------------------------------------------------ SojournRates
def test_rates_interpolate_between_bounds():
    """Check rates(h) follows Eqs. (28)-(29) with K = 2 and Eq. (1) diagonal."""
    law = SojournRates(EX2_LOW, EX2_HIGH, h_ref=2.0)
    for h, eps in [(0.0, 0.0), (1.0, 0.5), (2.0, 1.0), (7.0, 1.0)]:
        lam = law.rates(h)
        expected = (1 - eps) * EX2_LOW + eps * EX2_HIGH
        np.fill_diagonal(expected, -expected.sum(axis=1))
        np.testing.assert_allclose(lam, expected, atol=1e-15)
        np.testing.assert_allclose(lam.sum(axis=1), 0.0, atol=1e-12)
    consts = {'constant_low': EX2_LOW, 'constant_high': EX2_HIGH,
              'midpoint': (EX2_LOW + EX2_HIGH) / 2}
    for name, off in consts.items():
        law = SojournRates(EX2_LOW, EX2_HIGH, interpolation=name)
        for h in (0.0, 0.3, 50.0):
            lam = law.rates(h)
            np.testing.assert_allclose(lam - np.diag(np.diag(lam)), off, atol=1e-15)


def test_rates_ignore_given_diagonal():
    """Check diagonal bounds given by the user are ignored."""
    low = EX2_LOW.copy()
    high = EX2_HIGH.copy()
    np.fill_diagonal(low, [-0.2, -1.0, -2.26])     # the paper's implied diagonal bounds
    np.fill_diagonal(high, [-1.55, -2.61, -4.4])
    law = SojournRates(low, high)
    np.testing.assert_allclose(law.rates(5.0), SojournRates(EX2_LOW, EX2_HIGH).rates(5.0))
    np.testing.assert_array_equal(np.diag(law.low), 0.0)


@pytest.mark.parametrize('h_ref', [1.0, 2.5])
def test_closed_form_survival_matches_quadrature(h_ref):
    """Check the closed-form cumulative hazard against quadrature of rates(h)."""
    law = SojournRates(EX2_LOW, EX2_HIGH, h_ref=h_ref)
    for a in range(3):
        for h in (0.0, 0.4, h_ref, 3.7):
            integral, _ = integrate.quad(lambda u: -law.rates(u)[a, a], 0.0, h,
                                         points=[h_ref] if h > h_ref else None)
            assert law.cumulative_hazard(a, h) == pytest.approx(integral, rel=1e-9, abs=1e-12)
            expected = _ramp_cumulative_hazard(EX2_LOW[a].sum(), EX2_HIGH[a].sum(), h_ref, h)
            assert law.survival(a, h) == pytest.approx(math.exp(-expected), rel=1e-12)


@pytest.fixture(scope='module')
def ramp_path():
    """Return the seed 000 Example 2 ramp law and one long path of it."""
    law = SojournRates(EX2_LOW, EX2_HIGH, h_ref=1.0)
    return law, law.sample_path(4000.0, np.random.default_rng(11))


def test_ramp_sojourns_follow_exact_survival(ramp_path):
    """Check ramp sojourns against S(h) = exp(-int Lambda) (KS), and not exponential."""
    law, path = ramp_path
    for a, durations in enumerate(_sojourns_by_mode(path, 3)):
        lo, hi = EX2_LOW[a].sum(), EX2_HIGH[a].sum()

        def cdf(h, lo=lo, hi=hi):
            return 1.0 - np.exp(-_ramp_cumulative_hazard(lo, hi, 1.0, h))

        assert durations.size > 1500
        assert stats.kstest(durations, cdf).pvalue > P_KS, f'mode {a + 1}'
        # The ramp is not exponential: an exponential with the same mean is rejected
        # for mode 1, whose bounds differ most (0.2 vs 1.55).
        if a == 0:
            assert stats.kstest(durations, 'expon', args=(0, durations.mean())).pvalue < P_KS


def test_ramp_jump_probabilities(ramp_path):
    """Check jump frequencies against int lambda_ab(h) S_a(h) dh (binomial bounds)."""
    law, path = ramp_path
    counts = _jump_counts(path, 3)
    assert np.all(np.diag(counts) == 0)
    for a in range(3):
        probs = np.zeros(3)
        for b in range(3):
            if b == a:
                continue

            def density(h, a=a, b=b):
                return law.rates(h)[a, b] * law.survival(a, h)

            head, _ = integrate.quad(density, 0.0, 1.0)
            tail, _ = integrate.quad(density, 1.0, np.inf)
            probs[b] = head + tail
        assert probs.sum() == pytest.approx(1.0, abs=1e-8)
        total = counts[a].sum()
        for b in range(3):
            if b != a:
                sd = math.sqrt(total * probs[b] * (1 - probs[b]))
                assert abs(counts[a, b] - total * probs[b]) < Z_BOUND * sd, (a, b)


def test_constant_high_gives_exponential_sojourns():
    """Check constant_high gives exponential sojourns of rate sum(high)."""
    law = SojournRates(EX2_LOW, EX2_HIGH, interpolation='constant_high')
    path = law.sample_path(3000.0, np.random.default_rng(5))
    counts = _jump_counts(path, 3)
    for a, durations in enumerate(_sojourns_by_mode(path, 3)):
        rate = EX2_HIGH[a].sum()
        assert stats.kstest(durations, 'expon', args=(0, 1 / rate)).pvalue > P_KS
        assert _chi2_pvalue(counts[a], EX2_HIGH[a]) > P_KS


def test_midpoint_mean_sojourn():
    """Check midpoint mean sojourns are 2 / (sum low + sum high)."""
    law = SojournRates(EX2_LOW, EX2_HIGH, interpolation='midpoint')
    path = law.sample_path(2000.0, np.random.default_rng(8))
    for a, durations in enumerate(_sojourns_by_mode(path, 3)):
        mean = 2.0 / (EX2_LOW[a].sum() + EX2_HIGH[a].sum())
        assert abs(durations.mean() - mean) < Z_BOUND * mean / math.sqrt(durations.size)


@pytest.mark.parametrize('low, high, kwargs, message', [
    (np.zeros((2, 3)), np.zeros((2, 3)), {}, r'square matrix, got shape \(2, 3\)'),
    (np.zeros((2, 2)), EX2_HIGH, {}, r'same shape, got low \(2, 2\) and high \(3, 3\)'),
    ([[0, -0.1], [1, 0]], [[0, 1], [1, 0]], {}, r'lower rate bounds has a negative'),
    ([[0, 2], [1, 0]], [[0, 1], [1, 0]], {}, r'exceeds the upper one at \(1, 2\): 2 > 1'),
    ([[0, 1], [np.inf, 0]], [[0, 1], [1, 0]], {}, r'non-finite entry at \(2, 1\)'),
    ([[0, 0], [0, 0]], [[0, 1], [0, 0]], {}, r'mode 2 can never be left'),
    (EX2_LOW, EX2_HIGH, {'h_ref': 0.0}, r'h_ref must be > 0'),
    (EX2_LOW, EX2_HIGH, {'interpolation': 'linear'}, r"unknown interpolation 'linear'"),
])
def test_sojourn_rates_validation(low, high, kwargs, message):
    """Check every SojournRates validation error."""
    with pytest.raises(ValueError, match=message):
        SojournRates(low, high, **kwargs)


def test_constant_low_absorbing_mode():
    """Check a mode with zero lower bounds is absorbing under constant_low."""
    law = SojournRates([[0, 0], [1, 0]], [[0, 2], [1, 0]], interpolation='constant_low')
    path = law.sample_path(1e7, np.random.default_rng(0), initial=1)
    np.testing.assert_array_equal(path.modes, [1, 0])
    ramp = SojournRates([[0, 0], [1, 0]], [[0, 2], [1, 0]])
    assert ramp.sample_path(100.0, np.random.default_rng(0)).n_switches > 10


def test_sojourn_rates_argument_checks():
    """Check rates and survival reject bad arguments."""
    law = SojournRates(EX2_LOW, EX2_HIGH)
    with pytest.raises(ValueError, match='sojourn time must be >= 0'):
        law.rates(-0.1)
    with pytest.raises(ValueError, match=r'mode index 3 \(mode 4\)'):
        law.survival(3, 1.0)
    assert law.n_modes == 3
    assert 'ramp' in repr(law)


# ------------------------------------------------------------------------------ Markov
def test_markov_mean_sojourn_and_jumps():
    """Check Markov mean sojourns 1 / q_a and jump frequencies."""
    q = np.array([[0.0, 1.0, 0.5], [0.2, 0.0, 0.2], [3.0, 1.0, 0.0]])
    law = Markov(q)
    np.testing.assert_allclose(np.diag(law.generator), -q.sum(axis=1))
    path = law.sample_path(6000.0, np.random.default_rng(3))
    counts = _jump_counts(path, 3)
    for a, durations in enumerate(_sojourns_by_mode(path, 3)):
        mean = 1.0 / q[a].sum()
        assert durations.size > 400
        assert abs(durations.mean() - mean) < Z_BOUND * mean / math.sqrt(durations.size)
        assert _chi2_pvalue(counts[a], q[a]) > P_KS


def test_markov_ignores_diagonal_and_handles_absorbing_mode():
    """Check the recomputed diagonal and an absorbing mode."""
    law = Markov([[7.0, 2.0], [0.0, -3.0]])
    np.testing.assert_array_equal(law.generator, [[-2.0, 2.0], [0.0, 0.0]])
    path = law.sample_path(1e6, np.random.default_rng(0))
    np.testing.assert_array_equal(path.modes, [0, 1])
    assert law.sample_path(1e6, np.random.default_rng(0), initial=1).n_switches == 0


def test_markov_validation():
    """Check Markov validation errors."""
    message = r'generator has a negative off-diagonal entry at \(2, 1\)'
    with pytest.raises(ValueError, match=message):
        Markov([[-1, 1], [-0.5, 0.5]])
    with pytest.raises(ValueError, match='square'):
        Markov([1.0, 2.0])


# ------------------------------------------------------------------------ FixedSchedule
def test_fixed_schedule():
    """Check FixedSchedule cutting, mode_at and n_modes."""
    law = FixedSchedule([0.0, 2.0, 5.0], [1, 0, 2])
    assert law.n_modes == 3
    path = law.sample_path(4.0, None, initial=0)
    np.testing.assert_array_equal(path.times, [0.0, 2.0])
    np.testing.assert_array_equal(path.modes, [1, 0])
    assert path.t_end == 4.0
    full = law.sample_path(10.0, np.random.default_rng(0))
    probes = (0.0, 1.99, 2.0, 4.9, 5.0, 9.0, 20.0)
    assert [full.mode_at(t) for t in probes] == [1, 1, 0, 0, 2, 2, 2]
    np.testing.assert_allclose(full.sojourns(), [2.0, 3.0])
    assert FixedSchedule([0.0], [0], n_modes=3).n_modes == 3
    with pytest.raises(ValueError, match='uses mode 3 but the scenario has 2 modes'):
        FixedSchedule([0.0, 1.0], [0, 2], n_modes=2)
    with pytest.raises(ValueError, match='n_modes must be at least 1'):
        FixedSchedule([0.0], [0], n_modes=0)
    with pytest.raises(ValueError, match='t_end must be >= 0'):
        law.sample_path(-1.0)


@pytest.mark.parametrize('times, modes, kwargs, message', [
    ([], [], {}, 'at least one instant'),
    ([0.0, 1.0], [0], {}, 'same length, got 2 and 1'),
    ([0.5, 1.0], [0, 1], {}, r'times\[0\] must be 0, got 0.5'),
    ([0.0, 2.0, 2.0], [0, 1, 0], {}, 'strictly increasing, got 2 then 2 at positions 2 and 3'),
    ([0.0, np.nan], [0, 1], {}, 'switch times must be finite'),
    ([0.0, 1.0], [0, -1], {}, 'modes must be 0-based indices >= 0'),
    ([0.0, 1.0], [0, 1.5], {}, 'modes must be integers'),
    ([0.0, 1.0], [0, 1], {'t_end': 0.5}, 't_end 0.5 is before the last switch 1'),
])
def test_switching_path_validation(times, modes, kwargs, message):
    """Check every SwitchingPath validation error."""
    with pytest.raises(ValueError, match=message):
        SwitchingPath(times, modes, **kwargs)


def test_switching_path_basics():
    """Check dtype, read-only arrays and mode_at arguments."""
    path = SwitchingPath([0.0, 1.0], [2.0, 0.0], t_end=3.0)
    assert path.modes.dtype.kind == 'i'
    assert path.mode_at(0.5) == 2 and isinstance(path.mode_at(0.5), int)
    with pytest.raises(ValueError, match='time must be >= 0'):
        path.mode_at(-0.1)
    with pytest.raises(ValueError):
        path.times[0] = 1.0
    assert 'switches=1' in repr(path)
    assert SwitchingPath([0.0], [0]).t_end == 0.0


# -------------------------------------------------------------------------- determinism
LAWS_FOR_DETERMINISM = [
    SemiMarkov(JUMP, LAWS),
    SojournRates(EX2_LOW, EX2_HIGH),
    Markov(EX2_HIGH),
]


@pytest.mark.parametrize('law', LAWS_FOR_DETERMINISM, ids=lambda law: type(law).__name__)
def test_paths_are_deterministic_per_seed(law):
    """Check paths depend only on the generator seed."""
    first = law.sample_path(60.0, np.random.default_rng(123), initial=1)
    again = law.sample_path(60.0, np.random.default_rng(123), initial=1)
    other = law.sample_path(60.0, np.random.default_rng(124), initial=1)
    np.testing.assert_array_equal(first.times, again.times)
    np.testing.assert_array_equal(first.modes, again.modes)
    assert first.modes[0] == 1
    assert first.times.size != other.times.size or not np.array_equal(first.times, other.times)
    assert np.all(first.times <= 60.0)
    assert np.all(first.modes < law.n_modes)


@pytest.mark.parametrize('law', LAWS_FOR_DETERMINISM, ids=lambda law: type(law).__name__)
def test_zero_horizon_path(law):
    """Check t_end = 0 gives the initial mode only."""
    path = law.sample_path(0.0, np.random.default_rng(0), initial=2)
    np.testing.assert_array_equal(path.times, [0.0])
    np.testing.assert_array_equal(path.modes, [2])
    assert path.sojourns().size == 0


# ------------------------------------------------------------------------------ property
@st.composite
def schedules(draw):
    """Draw strictly increasing switch times from 0 and 0-based modes."""
    gaps = draw(st.lists(st.floats(1e-3, 10.0, allow_subnormal=False), max_size=12))
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    modes = draw(st.lists(st.integers(0, 4), min_size=times.size, max_size=times.size))
    return times, modes


@settings(max_examples=80, deadline=None)
@given(schedules(), st.floats(0.0, 1.0))
def test_mode_at_is_piecewise_constant(schedule, frac):
    """Check mode_at equals modes[k] on [times[k], times[k + 1])."""
    times, modes = schedule
    if np.any(np.diff(times) <= 0):   # cumulative rounding could tie two instants
        return
    path = FixedSchedule(times, modes).sample_path(float(times[-1]) + 1.0)
    for k in range(times.size):
        right = times[k + 1] if k + 1 < times.size else times[k] + 1.0
        inside = times[k] + frac * (right - times[k])
        if inside >= right:
            inside = np.nextafter(right, -np.inf)
        for t in (times[k], inside, np.nextafter(right, -np.inf)):
            assert path.mode_at(float(t)) == modes[k]
