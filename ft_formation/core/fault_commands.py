"""
Parse a live fault command, the text sent to ``/fault_injector/command``.

A command is one line of ``key=value`` tokens, e.g.
``'agent=2 channel=1 type=loe value=0.5 start=12'``; :func:`parse_command` turns it into
the spec mapping that :func:`ft_formation.core.faults.fault_from_spec` validates, the
same as a ``faults`` entry of a scenario file. Only the text is checked here.
"""

from __future__ import annotations

import re
import shlex

from ft_formation.core.faults import FaultSpecError

__all__ = ['parse_command']

_KEY_RE = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')
_NONE_WORDS = ('none', 'null')


def parse_command(text: str) -> dict:
    """
    Parse a fault command such as ``'agent=2 channel=1 type=loe value=0.5 start=12'``.

    Tokens are ``key=value`` separated by blanks; shell-style quotes allow blanks inside
    an expression (``value='0.5 + 0.1*sin(t)'``). ``agent`` and ``channel`` become int,
    ``end=none``/``null`` becomes None, numeric values become float, anything else stays
    a string (``type``, expressions). The result is meant for
    :func:`~ft_formation.core.faults.fault_from_spec`, which validates it.

    Parameters
    ----------
    text : str
        The command.

    Returns
    -------
    dict
        Key to converted value.

    Raises
    ------
    FaultSpecError
        A ValueError naming the malformed token (no ``=``, empty or invalid key, empty
        value, repeated key, non-integer agent/channel) or the unbalanced quote.

    """
    if not isinstance(text, str):
        raise FaultSpecError('command', f'must be a string, got {type(text).__name__}')
    try:
        tokens = shlex.split(text)
    except ValueError as exc:
        raise FaultSpecError('command', f'{exc} in {text!r}') from None
    if not tokens:
        raise FaultSpecError('command', 'empty')
    out: dict = {}
    for token in tokens:
        key, sep, raw = token.partition('=')
        if not sep:
            raise FaultSpecError(token, f'malformed token {token!r}: expected key=value')
        if not _KEY_RE.match(key):
            raise FaultSpecError(token, f'malformed token {token!r}: bad key {key!r}')
        if raw == '':
            raise FaultSpecError(token, f'malformed token {token!r}: empty value')
        if key in out:
            raise FaultSpecError(token, f'repeated key {key!r}')
        if key in ('agent', 'channel'):
            try:
                out[key] = int(raw)
            except ValueError:
                raise FaultSpecError(token, f'{key} must be an integer, got {raw!r}') from None
        elif key == 'end' and raw.lower() in _NONE_WORDS:
            out[key] = None
        elif key == 'type':
            out[key] = raw
        else:
            try:
                out[key] = float(raw)
            except ValueError:
                out[key] = raw
    return out
