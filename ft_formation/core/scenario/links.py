"""
Read the ``links`` section: the delay and loss of every directed link, and ``max_age``.

The delay is ``none``, ``constant``, ``uniform`` or a ``function`` ``tau(t)``; a function
delay is checked on the run grid against seed 000, Sec. 2.4 (``0 <= tau <= max``,
``|tau'| <= mu_bar < 1``). The loss is ``none``, ``bernoulli`` or ``gilbert_elliott``.
The result is a :class:`~ft_formation.core.scenario.model.LinkConfig`, checked by
building one link from it.
"""

from __future__ import annotations

import numbers
from typing import Any, Mapping

from ft_formation.core import fields
from ft_formation.core.errors import ConfigError
from ft_formation.core.expr import ExprError, TimeFunction
from ft_formation.core.scenario.model import LinkConfig
import numpy as np

__all__ = ['DELAY_BOUND_SLACK', 'read_links']

#: Slack allowed on the delay bound ``0 <= tau(t) <= max`` (floating-point noise).
DELAY_BOUND_SLACK = 1e-9

_DELAY_KEYS = {'none': (), 'constant': ('value',), 'uniform': ('max',),
               'function': ('expr', 'max', 'mu_bar')}
_LOSS_KEYS = {'none': (), 'bernoulli': ('p',),
              'gilbert_elliott': ('p_gb', 'p_bg', 'loss_good', 'loss_bad')}


def read_links(data: Any, key: str, duration: float, dt: float) -> LinkConfig:
    """
    Read ``links`` (absent: no delay, no loss, no age limit) for a run of ``duration``.

    Raises
    ------
    ConfigError
        A bad delay or loss spec, a function delay that breaks seed 000's bounds on the
        grid of step ``dt``, or a ``max_age`` not above the largest delay.

    """
    sec = fields.mapping(data if data is not None else {}, key, ('delay', 'loss', 'max_age'))
    dkey = fields.join_key(key, 'delay')
    dspec = sec.get('delay', {'type': 'none'})
    if not isinstance(dspec, Mapping) or 'type' not in dspec:
        raise ConfigError(dkey, 'expected {type: none|constant|uniform|function, ...}')
    dkind = fields.string(dspec['type'], fields.join_key(dkey, 'type'), tuple(_DELAY_KEYS))
    dspec = fields.mapping(dspec, dkey, ('type',) + _DELAY_KEYS[dkind])
    delay: dict[str, Any] = {'type': dkind}
    if dkind == 'constant':
        delay['value'] = fields.real(dspec.get('value'), fields.join_key(dkey, 'value'),
                                     lo=0.0)
    elif dkind == 'uniform':
        delay['max'] = fields.real(dspec.get('max'), fields.join_key(dkey, 'max'), lo=0.0)
    elif dkind == 'function':
        delay.update(_function_delay(dspec, dkey, duration, dt))
    lkey = fields.join_key(key, 'loss')
    lspec = sec.get('loss', {'type': 'none'})
    if not isinstance(lspec, Mapping) or 'type' not in lspec:
        raise ConfigError(lkey, 'expected {type: none|bernoulli|gilbert_elliott, ...}')
    lkind = fields.string(lspec['type'], fields.join_key(lkey, 'type'), tuple(_LOSS_KEYS))
    required = ('type', 'p') if lkind == 'bernoulli' else (
        ('type', 'p_gb', 'p_bg') if lkind == 'gilbert_elliott' else ('type',))
    lspec = fields.mapping(lspec, lkey, ('type',) + _LOSS_KEYS[lkind], required)
    loss: dict[str, Any] = {'type': lkind}
    defaults = {'loss_good': 0.0, 'loss_bad': 1.0}
    for name in _LOSS_KEYS[lkind]:
        loss[name] = fields.real(lspec.get(name, defaults.get(name)),
                                 fields.join_key(lkey, name), lo=0.0, hi=1.0)
    if lkind == 'gilbert_elliott' and loss['p_gb'] + loss['p_bg'] <= 0.0:
        raise ConfigError(lkey, 'p_gb and p_bg must not both be zero')
    max_age = sec.get('max_age')
    if max_age is not None:
        max_age = fields.real(max_age, fields.join_key(key, 'max_age'), lo=0.0, lo_open=True)
    config = LinkConfig(delay, loss, max_age)
    if max_age is not None and max_age <= config.max_delay():
        raise ConfigError(fields.join_key(key, 'max_age'), f'must exceed the largest delay '
                          f'{config.max_delay():g} s, else every sample expires')
    try:
        config.make_link(0, 1, 0)
    except ValueError as exc:
        raise ConfigError(key, str(exc)) from None
    return config


def _function_delay(spec: Mapping, key: str, duration: float, dt: float) -> dict:
    """Validate ``tau(t)`` against seed 000, Sec. 2.4: ``0 <= tau <= max``, ``|tau'| < 1``."""
    ekey = fields.join_key(key, 'expr')
    if 'expr' not in spec:
        raise ConfigError(ekey, "missing required key for type 'function'")
    src = spec['expr']
    if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
        raise ConfigError(ekey, f'expected an expression, got {fields.type_name(src)}')
    try:
        fn = TimeFunction(src)
    except ExprError as exc:
        raise fields.expr_error(ekey, exc) from None
    grid = fields.time_grid(duration, dt)
    try:
        values = np.array([fn(float(t)) for t in grid])
        slopes = np.abs(np.array([fn.derivative(float(t)) for t in grid]))
    except ExprError as exc:
        raise fields.expr_error(ekey, exc) from None
    if not np.all(np.isfinite(values)) or not np.all(np.isfinite(slopes)):
        k = int(np.flatnonzero(~(np.isfinite(values) & np.isfinite(slopes)))[0])
        raise ConfigError(ekey, f'delay is not finite at t={grid[k]:.2f} s')
    if 'max' in spec:
        tau_max = fields.real(spec['max'], fields.join_key(key, 'max'), lo=0.0)
    else:
        tau_max = max(0.0, float(values.max()))
    low = int(np.argmin(values))
    if values[low] < -DELAY_BOUND_SLACK:
        raise ConfigError(ekey, f'delay tau(t) = {values[low]:.4g} < 0 at t={grid[low]:.2f} s')
    high = int(np.argmax(values))
    if values[high] > tau_max + DELAY_BOUND_SLACK:
        raise ConfigError(ekey, f'delay tau(t) = {values[high]:.4g} exceeds max {tau_max:g} '
                          f'at t={grid[high]:.2f} s')
    steep = int(np.argmax(slopes))
    if slopes[steep] >= 1.0:
        raise ConfigError(ekey, f"delay slope |tau'(t)| = {slopes[steep]:.3g} at "
                          f't={grid[steep]:.2f} s is not < 1 (seed 000, Sec. 2.4 needs '
                          "|tau'| <= mu_bar < 1)")
    observed = float(slopes.max())
    if 'mu_bar' in spec:
        mu_bar = fields.real(spec['mu_bar'], fields.join_key(key, 'mu_bar'), lo=0.0)
        if mu_bar >= 1.0:
            raise ConfigError(fields.join_key(key, 'mu_bar'), f'must be < 1, got {mu_bar:g}')
        if observed > mu_bar + 1e-6:
            raise ConfigError(ekey, f"delay slope |tau'(t)| reaches {observed:.3g} > mu_bar "
                              f'{mu_bar:g} at t={grid[steep]:.2f} s')
    else:
        mu_bar = observed
    return {'expr': fn.source, 'max': tau_max, 'mu_bar': mu_bar}
