"""Tests of the receiver-side link model (delay, loss, hold-last, expiry, stats)."""

import math
import random
import time

from ft_formation.core import channel
from ft_formation.core.channel import (
    BernoulliLoss, ConstantDelay, counter_uniforms, DOMAIN_LINK, FunctionDelay,
    GilbertElliottLoss, Link, NoDelay, NoLoss, UniformDelay)
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.stats import binomtest


EPS = 1e-12


def tau_ex1(t):
    """Return seed 000 Ex. 1 delay 0.2 - 0.2 cos t (notes_000 Sec. 4)."""
    return 0.2 - 0.2 * math.cos(t)


def check_invariants(link):
    """Assert the stats identity and one delay per delivery."""
    s = link.stats
    assert s.sent == s.dropped + s.delivered + s.discarded + link.pending
    assert len(s.delays) == s.delivered


# Offers and queries interleaved in time: (gap to the next event, kind).
events = st.lists(
    st.tuples(st.floats(0.0, 0.3, allow_nan=False), st.booleans()), min_size=1, max_size=60)


def run_against_reference(link, evs, artificial_delay):
    """Drive ``link`` and compare every answer with a brute-force reference."""
    t = 0.0
    seq = 0
    released = []           # (stamp, seq, release) of every non-lost sample
    last = None
    for gap, is_offer in evs:
        t += gap
        if is_offer:
            kept = link.offer(t, seq, np.array([t, seq]))
            if kept:
                released.append((t, seq, t + artificial_delay(t, seq)))
            seq += 1
        else:
            sample = link.latest(t)
            ready = [r for r in released if r[2] <= t]
            if not ready:
                assert sample is None
            else:
                stamp, rseq, _ = max(ready)
                assert sample is not None
                assert (sample.stamp, sample.seq) == (stamp, rseq)
                # never used before stamp + tau(stamp)
                assert t - sample.stamp >= artificial_delay(sample.stamp, sample.seq) - EPS
                assert sample.release <= t
                assert np.array_equal(sample.payload, [sample.stamp, sample.seq])
                if last is not None:
                    assert (sample.stamp, sample.seq) >= last
                last = (sample.stamp, sample.seq)
        check_invariants(link)


@settings(max_examples=80, deadline=None)
@given(evs=events, seed=st.integers(0, 2**31))
def test_function_delay_never_early(evs, seed):
    """Check tau(t) = 0.2 - 0.2 cos t: never used before stamp + tau."""
    link = Link(1, 2, FunctionDelay(tau_ex1, 0.4), BernoulliLoss(0.2), None, seed)
    run_against_reference(link, evs, lambda s, q: tau_ex1(s))
    for d in link.stats.delays:
        assert d >= 0.0


@settings(max_examples=80, deadline=None)
@given(evs=events, seed=st.integers(0, 2**31))
def test_uniform_delay_never_early(evs, seed):
    """Check the uniform delay: never used before stamp + u tau_max."""
    tau_max = 0.5

    def artificial(stamp, seq):
        """Return the artificial delay recomputed from the counter-based key."""
        u = counter_uniforms((DOMAIN_LINK, seed, 0, 3, seq), 2)[1]
        return u * tau_max

    link = Link(0, 3, UniformDelay(tau_max), NoLoss(), None, seed)
    run_against_reference(link, evs, artificial)


def test_function_delay_clipped_into_bounds():
    """Clip the delay function into [0, tau_max]."""
    d = FunctionDelay(lambda t: t - 1.0, 0.5)
    assert d.delay(0.0, 0.3) == 0.0
    assert d.delay(1.2, 0.3) == pytest.approx(0.2)
    assert d.delay(9.0, 0.3) == 0.5
    assert d.max_delay == 0.5
    with pytest.raises(ValueError):
        FunctionDelay(lambda t: float('nan'), 0.5).delay(0.0, 0.0)


def test_delay_models_basic():
    """Check the values of the simple delay models."""
    assert NoDelay().delay(3.0, 0.9) == 0.0 and NoDelay().max_delay == 0.0
    assert ConstantDelay(0.3).delay(1.0, 0.1) == 0.3
    assert UniformDelay(0.4).delay(1.0, 0.25) == pytest.approx(0.1)
    assert UniformDelay(0.4).max_delay == 0.4


def test_hold_last():
    """Hold the sample in use until a newer one is released."""
    link = Link(0, 1, ConstantDelay(0.1), NoLoss(), None, 0)
    assert link.offer(0.0, 0, np.array([1.0]))
    assert link.latest(0.05) is None
    s0 = link.latest(0.1)
    assert s0.seq == 0 and s0.release == pytest.approx(0.1)
    assert link.latest(0.5).seq == 0                     # held
    link.offer(0.2, 1, np.array([2.0]))
    assert link.latest(0.25).seq == 0                    # newer not yet released
    assert link.latest(0.31).seq == 1
    assert link.latest(10.0).seq == 1
    assert link.stats.delivered == 2
    assert link.stats.delays == pytest.approx([0.1, 0.11])
    check_invariants(link)


def test_out_of_order_release():
    """Never return an older sample released after a newer one."""
    # decreasing delay: sample 0 is released after sample 1
    link = Link(0, 1, FunctionDelay(lambda t: 0.5 - 4.0 * t, 1.0), NoLoss(), None, 0)
    link.offer(0.0, 0, [0.0])        # release 0.5
    link.offer(0.1, 1, [1.0])        # release 0.2
    assert link.pending == 1         # sample 0 can never be returned: discarded at once
    assert link.latest(0.15) is None
    assert link.latest(0.2).seq == 1
    assert link.latest(0.6).seq == 1  # the older sample is never returned
    assert link.stats.discarded == 1
    check_invariants(link)


def test_out_of_order_arrival():
    """Discard samples arriving after a newer one is in use."""
    link = Link(0, 1, NoDelay(), NoLoss(), None, 0)
    link.offer(0.2, 2, [2.0])
    link.offer(0.1, 1, [1.0])        # arrives late, older stamp, released no later: dropped
    assert link.latest(0.3).seq == 2
    link.offer(0.0, 0, [0.0])        # older than the sample in use
    assert link.latest(0.4).seq == 2
    assert link.stats.delivered == 1 and link.stats.discarded == 2
    check_invariants(link)


def test_superseded_before_query():
    """Return only the newest of several released samples."""
    link = Link(0, 1, ConstantDelay(0.1), NoLoss(), None, 0)
    for k in range(5):
        link.offer(0.02 * k, k, [k])
    assert link.pending == 5
    assert link.latest(1.0).seq == 4
    assert link.stats.discarded == 4 and link.stats.delivered == 1
    check_invariants(link)


def test_expiry():
    """Refuse samples older than max_age and count each once."""
    link = Link(0, 1, ConstantDelay(0.1), NoLoss(), 0.5, 0)
    link.offer(0.0, 0, [0.0])
    assert link.latest(0.1).seq == 0
    assert link.latest(0.5).seq == 0
    assert link.latest(0.6) is None
    assert link.stats.expired == 1
    assert link.latest(0.7) is None
    assert link.stats.expired == 1                       # counted once
    link.offer(0.65, 1, [1.0])
    assert link.latest(0.75).seq == 1
    assert link.latest(1.1).seq == 1
    assert link.latest(1.2) is None
    assert link.stats.expired == 2
    assert link.stats.delivered == 2
    check_invariants(link)


def test_expired_before_first_use():
    """Count a sample that expires before first use as discarded."""
    link = Link(0, 1, ConstantDelay(1.0), NoLoss(), 0.5, 0)
    link.offer(0.0, 0, [0.0])
    assert link.latest(2.0) is None
    assert link.stats.expired == 1 and link.stats.delivered == 0
    assert link.stats.discarded == 1
    check_invariants(link)


def test_payload_copied_and_read_only():
    """Store a read-only copy of the payload."""
    link = Link(0, 1, NoDelay(), NoLoss(), None, 0)
    data = np.array([1.0, 2.0])
    link.offer(0.0, 0, data)
    data[0] = 99.0
    sample = link.latest(0.0)
    assert sample.payload[0] == 1.0
    with pytest.raises(ValueError):
        sample.payload[0] = 5.0


def test_bernoulli_rate_binomial_band():
    """Keep the Bernoulli loss count inside the 99.9 % band."""
    p, n = 0.2, 20000
    link = Link(2, 5, NoDelay(), BernoulliLoss(p), None, 11)
    lost = sum(not link.offer(0.02 * k, k, [0.0]) for k in range(n))
    assert link.stats.dropped == lost
    assert binomtest(lost, n, p).pvalue > 1e-3          # inside the 99.9 % band
    assert BernoulliLoss(p).mean_loss == p


def test_gilbert_elliott_rate_and_bursts():
    """Match the stationary loss rate and mean burst 1/p_bg."""
    p_gb, p_bg, n = 0.05, 0.25, 50000
    model = GilbertElliottLoss(p_gb, p_bg)
    assert model.pi_bad == pytest.approx(p_gb / (p_gb + p_bg))
    assert model.mean_loss == pytest.approx(1.0 / 6.0)
    link = Link(0, 1, NoDelay(), model, None, 5)
    lost = [not link.offer(0.02 * k, k, [0.0]) for k in range(n)]
    rate = sum(lost) / n
    # Markov-correlated indicator: var = pi(1-pi)(1+lam)/(1-lam)/n, lam = 1-p_gb-p_bg
    pi = model.mean_loss
    lam = 1.0 - p_gb - p_bg
    sd = math.sqrt(pi * (1 - pi) * (1 + lam) / (1 - lam) / n)
    assert abs(rate - pi) < 4.0 * sd
    bursts, run = [], 0
    for x in lost:
        if x:
            run += 1
        elif run:
            bursts.append(run)
            run = 0
    mean_burst = sum(bursts) / len(bursts)
    # geometric burst length: mean 1/p_bg, var (1-p_bg)/p_bg**2
    sd_burst = math.sqrt((1 - p_bg) / p_bg**2 / len(bursts))
    assert abs(mean_burst - 1.0 / p_bg) < 4.0 * sd_burst


def test_gilbert_elliott_partial_loss_rate():
    """Match mean_loss with partial per-state losses."""
    model = GilbertElliottLoss(0.1, 0.2, loss_good=0.1, loss_bad=0.7)
    pi_b = 0.1 / 0.3
    assert model.mean_loss == pytest.approx(pi_b * 0.7 + (1 - pi_b) * 0.1)
    link = Link(0, 1, NoDelay(), model, None, 2)
    n = 40000
    rate = sum(not link.offer(k * 0.01, k, [0]) for k in range(n)) / n
    assert abs(rate - model.mean_loss) < 0.02


def test_loss_model_shared_instance_is_copied():
    """Give each link its own copy of the loss state."""
    model = GilbertElliottLoss(0.5, 0.1)
    a = Link(0, 1, NoDelay(), model, None, 3)
    b = Link(0, 1, NoDelay(), model, None, 3)
    ra = [a.offer(k, k, [0]) for k in range(200)]
    rb = [b.offer(k, k, [0]) for k in range(200)]
    assert ra == rb
    assert model.bad is False


@pytest.mark.parametrize('loss', [BernoulliLoss(0.3), GilbertElliottLoss(0.1, 0.3)])
def test_same_seed_same_decisions_any_order(loss):
    """Make loss decisions independent of the offer order."""
    n = 300
    order = list(range(n))
    shuffled = order[:]
    random.Random(4).shuffle(shuffled)
    results = []
    for seqs in (order, shuffled, order[::-1]):
        link = Link(3, 4, NoDelay(), loss, None, 42)
        kept = {k: link.offer(0.02 * k, k, [k]) for k in seqs}
        results.append([kept[k] for k in order])
    assert results[0] == results[1] == results[2]
    other = Link(3, 4, NoDelay(), loss, None, 43)
    assert [other.offer(0.02 * k, k, [k]) for k in order] != results[0]
    flipped = Link(4, 3, NoDelay(), loss, None, 42)
    assert [flipped.offer(0.02 * k, k, [k]) for k in order] != results[0]


def test_same_seed_same_deliveries_any_order():
    """Make deliveries independent of the offer order."""
    n = 100
    order = list(range(n))
    shuffled = order[:]
    random.Random(9).shuffle(shuffled)
    answers = []
    for seqs in (order, shuffled):
        link = Link(0, 2, UniformDelay(0.3), BernoulliLoss(0.2), None, 7)
        for k in seqs:
            link.offer(0.02 * k, k, [k])
        got = []
        for j in range(300):
            s = link.latest(0.01 * j)
            got.append(None if s is None else (s.seq, s.release))
        answers.append(got)
    assert answers[0] == answers[1]


def test_gilbert_elliott_gap_is_advanced():
    """Advance the chain through sequence numbers never offered."""
    # a sequence number never offered (lost in transport) still advances the chain
    full = Link(0, 1, NoDelay(), GilbertElliottLoss(0.2, 0.2), None, 1)
    gappy = Link(0, 1, NoDelay(), GilbertElliottLoss(0.2, 0.2), None, 1)
    a = [full.offer(k, k, [0]) for k in range(100)]
    b = {k: gappy.offer(k, k, [0]) for k in range(100) if k % 7}
    assert all(a[k] == v for k, v in b.items())
    assert gappy.offer(5, 5, [0]) is False                 # duplicate: counted as dropped


def test_stats_consistent_random_run():
    """Keep the stats consistent in a random run with expiry."""
    rng = np.random.default_rng(0)
    link = Link(0, 1, UniformDelay(0.4), GilbertElliottLoss(0.1, 0.4), 0.3, 8)
    seq = 0
    for j in range(3000):
        now = 0.01 * j
        if rng.random() < 0.5:
            link.offer(now, seq, [now])
            seq += 1
        s = link.latest(now)
        if s is not None:
            assert now - s.stamp <= 0.3
            assert now - s.stamp >= s.release - s.stamp - EPS
        check_invariants(link)
    d = link.stats.as_dict()
    assert d['sent'] == seq
    assert set(d) >= {'sent', 'delivered', 'dropped', 'expired', 'delay_mean', 'delay_max',
                      'delay_min'}
    assert d['delay_min'] <= d['delay_mean'] <= d['delay_max'] <= 0.3 + EPS
    assert d['expired'] > 0 and d['dropped'] > 0


def test_stats_empty():
    """Report None delays before any delivery."""
    d = Link(0, 1).stats.as_dict()
    assert d['sent'] == 0 and d['delay_mean'] is None


def test_pending_store_bounded(monkeypatch):
    """Bound the pending store by MAX_PENDING."""
    monkeypatch.setattr(channel, 'MAX_PENDING', 10)
    link = Link(0, 1, ConstantDelay(100.0), NoLoss(), None, 0)
    for k in range(50):
        link.offer(0.01 * k, k, [k])
    assert link.pending == 10
    assert link.stats.discarded == 40
    assert link.latest(200.0).seq == 49
    check_invariants(link)


def test_pending_is_staircase():
    """Keep only samples that can still be returned."""
    link = Link(0, 1, UniformDelay(2.0), NoLoss(), None, 3)
    for k in range(500):
        link.offer(0.02 * k, k, [k])
    rel = [s.release for s in link._pending]
    assert all(a < b for a, b in zip(rel, rel[1:]))
    assert link.pending < 150
    check_invariants(link)


def test_validation():
    """Reject bad parameters of the models and the link."""
    with pytest.raises(ValueError):
        ConstantDelay(-0.1)
    with pytest.raises(ValueError):
        UniformDelay(float('inf'))
    with pytest.raises(ValueError):
        FunctionDelay(0.3, 1.0)
    with pytest.raises(ValueError):
        BernoulliLoss(1.5)
    with pytest.raises(ValueError):
        GilbertElliottLoss(0.0, 0.0)
    with pytest.raises(ValueError):
        GilbertElliottLoss(0.1, 0.1, loss_bad=2.0)
    with pytest.raises(ValueError):
        Link(-1, 0)
    with pytest.raises(ValueError):
        Link(0, 1, seed=-3)
    with pytest.raises(ValueError):
        Link(0, 1, max_age=0.0)
    link = Link(0, 1)
    with pytest.raises(ValueError):
        link.offer(float('nan'), 0, [0])
    with pytest.raises(ValueError):
        link.offer(0.0, -1, [0])
    with pytest.raises(ValueError):
        link.offer(0.0, 1.5, [0])


def test_counter_uniforms_deterministic():
    """Give the same uniforms for the same key only."""
    a = counter_uniforms((1, 2, 3, 4), 2)
    assert a == counter_uniforms((1, 2, 3, 4), 2)
    assert a != counter_uniforms((1, 2, 3, 5), 2)
    assert all(0.0 <= x < 1.0 for x in a)


def test_cost_per_sample():
    """Measure offer + latest for 50 Hz x 30 links."""
    links = [Link(i % 6, (i + 1) % 6, UniformDelay(0.4), GilbertElliottLoss(0.05, 0.3), 1.0, 1)
             for i in range(30)]
    payload = np.zeros(8)
    t0 = time.perf_counter()
    for k in range(50):              # one second at 50 Hz on 30 links
        for link in links:
            link.offer(0.02 * k, k, payload)
            link.latest(0.02 * k)
    per_sample = (time.perf_counter() - t0) / 1500
    assert per_sample < 500e-6       # measured ~15 us; generous bound for slow CI


def test_an_idle_link_keeps_carrying_samples():
    """advance(): a link the topology does not use releases, and holds the newest sample."""
    link = Link(0, 1, ConstantDelay(0.2), NoLoss(), max_age=None, seed=0)
    for k in range(50):
        link.offer(0.02 * k, k, np.array([float(k)]))
        link.advance(0.02 * k)
        s = link.stats
        assert s.sent == s.dropped + s.delivered + s.discarded + link.pending
    assert link.stats.delivered == 0
    sample = link.latest(0.98)               # used again: x_j(t - tau), no older one
    assert sample.stamp == pytest.approx(0.78) and link.stats.delivered == 1
    assert link.stats.delays == [pytest.approx(0.2)]
    s = link.stats
    assert s.sent == s.dropped + s.delivered + s.discarded + link.pending


def test_a_link_draws_its_uniforms_only_for_a_model_that_reads_them(monkeypatch):
    """
    Ideal or deterministic links skip the per-sample hash and deliver the same samples.

    Failing case: a Bernoulli link must draw (its decisions are the uniforms).
    """
    calls = []
    real = channel.counter_uniforms
    monkeypatch.setattr(channel, 'counter_uniforms',
                        lambda key, n=2: calls.append(key) or real(key, n))

    def run(link):
        got = []
        for k in range(50):
            link.offer(0.02 * k, k, np.array([float(k)]))
            sample = link.latest(0.02 * k + 0.05)
            got.append(None if sample is None else sample.seq)
        return got
    ideal = run(Link(0, 1, ConstantDelay(0.04), NoLoss(), seed=3))
    assert calls == []
    forced = Link(0, 1, ConstantDelay(0.04), NoLoss(), seed=3)
    forced._draws = True                     # as before: draw for every sample
    assert run(forced) == ideal and len(calls) == 50
    calls.clear()
    run(Link(0, 1, NoDelay(), BernoulliLoss(0.3), seed=3))
    assert len(calls) == 50
