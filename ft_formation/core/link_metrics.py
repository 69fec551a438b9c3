"""
Measures of a run's links: delivered delays against both bounds, and what became of every sample.

Both delay bounds of the link model are checked on what the agents really used (the
trace's ``used_stamp``): a sample is first used no earlier than ``tau(stamp)`` after its
stamp and no later than ``tau_max + dt``; holding a sample beyond ``tau_max + dt`` after
a loss is reported as stale use. The counters of ``core.channel.LinkStats`` are turned
into shares that each mean one thing (loss, supersession, expiry). Everything here reads
a :class:`~ft_formation.core.run_trace.Trace`, so ROS and offline runs are measured alike.

References
----------
Yu et al., Drones 2024 (seed 000), Sec. 2.4: ``0 <= tau(t) <= tau_bar``, the delayed
neighbour value ``x_j(t - tau(t))``.

"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ['DELAY_TOL', 'link_bounds', 'link_delays', 'link_statistics']

#: Tolerance of the delay check: a margin above ``-DELAY_TOL`` counts as satisfied.
DELAY_TOL = 1e-9


def _first_use_ticks(stamps: np.ndarray) -> np.ndarray:
    """Return the ticks at which a new sample (a stamp not seen at the tick before) is used."""
    stamps = np.asarray(stamps, dtype=float)
    finite = np.isfinite(stamps)
    previous = np.concatenate(([np.nan], stamps[:-1]))
    with np.errstate(invalid='ignore'):
        new = finite & ~(np.isfinite(previous) & (stamps == previous))
    return np.flatnonzero(new)


def link_delays(trace, tau: Callable[[float], float] | None = None,
                tau_max: float | None = None) -> dict:
    """
    Return the delivered delay of every link from the trace's ``used_stamp``.

    The delay at tick k is ``t_k - used_stamp_k``. A sample is *delivered* at the first
    tick it is in use (its stamp differs from the tick before); the delay statistics are
    taken over these first uses, the delay the receiver experienced (the same as
    ``core.channel.LinkStats.delays``). ``age_mean`` is the mean over all ticks (the
    age of the information in use, hold-last included).

    Parameters
    ----------
    trace : Trace
        The run.
    tau : callable, optional
        ``tau(stamp) -> float``, the artificial delay the link model must apply to a sample
        of that stamp. When given, ``margin_min`` is the smallest ``delay - tau(stamp)``
        over the delivered samples (lower bound).
    tau_max : float, optional
        The delay bound ``tau_bar``: a sample is first used at the first tick at or after
        its release, so its delay is at most ``tau_max + dt``; ``upper_margin_min`` is the
        smallest ``tau_max + dt - delay``. The age of the sample in use at a tick may
        exceed it only by holding the last sample after a loss (the paper has no loss):
        ``stale_fraction`` is the share of in-use ticks with an age above ``tau_max + dt``.
        ``delay_ok`` says whether both margins are ``>= -1e-9`` (those given).

    Returns
    -------
    dict
        ``'j->i'`` (1-based ids) to ``{samples, delay_mean, delay_min, delay_max,
        age_mean, age_max, margin_min, upper_margin_min, stale_fraction, delay_ok}``.

    """
    t = np.asarray(trace.t, dtype=float)
    out = {}
    for a, series in enumerate(trace.used_stamp):
        receiver = trace.agent_ids[a]
        for sender in sorted(series):
            stamps = np.asarray(series[sender], dtype=float)
            age = t - stamps
            ticks = _first_use_ticks(stamps)
            delays = age[ticks]
            in_use = age[np.isfinite(age)]
            entry = {
                'samples': int(ticks.size),
                'delay_mean': float(np.mean(delays)) if delays.size else math.nan,
                'delay_min': float(np.min(delays)) if delays.size else math.nan,
                'delay_max': float(np.max(delays)) if delays.size else math.nan,
                'age_mean': _finite_mean(age),
                'age_max': float(np.max(in_use)) if in_use.size else math.nan,
                'margin_min': math.nan,
                'upper_margin_min': math.nan,
                'stale_fraction': math.nan,
                'delay_ok': None,
            }
            checks = []
            if tau is not None and delays.size:
                margins = np.array([d - float(tau(float(s)))
                                    for d, s in zip(delays, stamps[ticks])])
                entry['margin_min'] = float(np.min(margins))
                checks.append(entry['margin_min'])
            if tau_max is not None and delays.size:
                bound = float(tau_max) + float(trace.dt)
                entry['upper_margin_min'] = float(np.min(bound - delays))
                entry['stale_fraction'] = float(np.mean(in_use > bound + DELAY_TOL))
                checks.append(entry['upper_margin_min'])
            if checks:
                entry['delay_ok'] = bool(min(checks) >= -DELAY_TOL)
            out[f'{int(sender)}->{int(receiver)}'] = entry
    return out


def _finite_mean(values: np.ndarray) -> float:
    """Return the mean of the finite entries (NaN if none)."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else math.nan


def _link_order(key: str) -> tuple:
    """Sort key of ``'j->i'``: by receiver, then sender (text keys last)."""
    sender, _, receiver = key.partition('->')
    try:
        return (0, int(receiver), int(sender))
    except ValueError:
        return (1, key, '')


def link_statistics(trace, tau: Callable[[float], float] | None = None,
                    tau_max: float | None = None) -> dict:
    """
    Return per-link message counts (from ``trace.links``) and delivered delays.

    Each count means one thing (issue 13, item 3): of the samples ``sent`` on a link,
    ``dropped`` were lost by the loss model (``loss_rate = dropped / sent``, comparable
    with the scenario's loss probability), ``discarded`` were superseded by a newer one
    before any use (``superseded_fraction``), ``expired`` became older than ``max_age``
    while in use (``expired_fraction``), ``delivered`` were used. Links carry samples in
    every mode, so ``sent`` does not depend on which links the topology uses.

    Parameters
    ----------
    trace : Trace
        The run.
    tau, tau_max : callable, float, optional
        See :func:`link_delays`.

    Returns
    -------
    dict
        ``per_link``: ``'j->i'`` to ``{sent, delivered, dropped, expired, discarded,
        loss_rate, superseded_fraction, expired_fraction, delivered_ratio}`` (counts None
        when ``trace.links`` lacks the link) merged with :func:`link_delays`; the totals
        and rates over all links; ``stale_fraction`` (in-use ticks over all links);
        ``margin_min``, ``upper_margin_min`` (worst over links) and ``delay_ok`` (None
        without ``tau`` and ``tau_max``).

    """
    delays = link_delays(trace, tau, tau_max)
    per_link = {}
    names = ('sent', 'delivered', 'dropped', 'expired', 'discarded')
    totals = dict.fromkeys(names, 0)
    empty = {'samples': 0, 'delay_mean': math.nan, 'delay_min': math.nan,
             'delay_max': math.nan, 'age_mean': math.nan, 'age_max': math.nan,
             'margin_min': math.nan, 'upper_margin_min': math.nan,
             'stale_fraction': math.nan, 'delay_ok': None}
    for key in sorted(set(trace.links) | set(delays), key=_link_order):
        stats = trace.links.get(key) or {}
        entry = {}
        for name in names:
            value = stats.get(name)
            entry[name] = None if value is None else int(value)
            if value is not None:
                totals[name] += int(value)
        entry.update(_rates(entry))
        entry.update(delays.get(key, empty))
        per_link[key] = entry
    in_use = [(e['stale_fraction'], _in_use_ticks(trace, key)) for key, e in per_link.items()
              if math.isfinite(e['stale_fraction'])]
    weight = sum(w for _, w in in_use)
    worst = {name: min((e[name] for e in per_link.values() if math.isfinite(e[name])),
                       default=math.nan) for name in ('margin_min', 'upper_margin_min')}
    margins = [m for m in worst.values() if math.isfinite(m)]
    return {
        'per_link': per_link,
        **totals,
        **_rates(totals),
        'stale_fraction': (sum(f * w for f, w in in_use) / weight) if weight else math.nan,
        **worst,
        'delay_ok': (None if (tau is None and tau_max is None) or not margins
                     else bool(min(margins) >= -DELAY_TOL)),
    }


def _rates(counts: dict) -> dict:
    """Return the loss, superseded, expired and delivered shares of ``counts['sent']``."""
    sent = counts.get('sent')

    def share(name):
        value = counts.get(name)
        return value / sent if sent and value is not None else math.nan
    return {'loss_rate': share('dropped'), 'superseded_fraction': share('discarded'),
            'expired_fraction': share('expired'), 'delivered_ratio': share('delivered')}


def _in_use_ticks(trace, key: str) -> int:
    """Return the number of ticks at which link ``'j->i'`` had a sample in use."""
    sender, _, receiver = key.partition('->')
    try:
        a = list(trace.agent_ids).index(int(receiver))
        stamps = np.asarray(trace.used_stamp[a][int(sender)], dtype=float)
    except (ValueError, KeyError, IndexError):
        return 0
    return int(np.isfinite(stamps).sum())


def link_bounds(scenario) -> dict:
    """
    Return the ``tau`` and ``tau_max`` a run of ``scenario`` is checked against.

    ``tau(stamp)`` is the smallest artificial delay of a sample of that stamp (``u = 0``
    for a random delay); ``tau_max`` the delay model's bound. Every summary (offline, ROS,
    the golden check) takes them from here.
    """
    model = scenario.link.delay_model()
    return {'tau': lambda stamp: model.delay(stamp, 0.0), 'tau_max': scenario.link.max_delay()}
