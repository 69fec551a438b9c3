"""
The scenario file's field toolkit: YAML reading and one validator per kind of value.

Every validator takes the value and its dotted ``key`` and raises
:class:`~ft_formation.core.errors.ConfigError` (``KEY: MESSAGE``, one line) on the first
problem. List positions in keys count from 1 (:func:`join_key` with an int). The scenario
loader and every method module (``core/registry.py``: a method's parameter schema) use
these, so that a method's errors read like the loader's.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import Any, Mapping, Sequence

from ft_formation.core.errors import ConfigError
from ft_formation.core.expr import ExprError, VectorFunction
import numpy as np
import yaml


def frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


# ------------------------------------------------------------------------ YAML reading
class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects duplicate mapping keys."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, 'unhashable mapping key', key_node.start_mark) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None, f'duplicate key {key!r}', key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                              _construct_mapping)


def read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError('<file>', f'cannot read: {exc}') from None
    try:
        # Same construction rules as yaml.safe_load (SafeLoader), plus duplicate-key errors.
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (safe loader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
        where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc)
        context = getattr(exc, 'context', None)
        text = f'{where}{problem}' + (f' ({context})' if context else '')
        raise ConfigError('<yaml>', f'invalid YAML: {text}') from None


# ------------------------------------------------------------------------ primitives
def join_key(parent: str, child: str | int) -> str:
    """Join a dotted key; ints are 0-based positions shown 1-based."""
    if isinstance(child, int):
        return f'{parent}[{child + 1}]'
    return f'{parent}.{child}' if parent else child


def mapping(value: Any, key: str, allowed: Sequence[str],
            required: Sequence[str] = ()) -> dict:
    if not isinstance(value, Mapping):
        raise ConfigError(key or '<root>',
                          f'expected a mapping, got {type_name(value)}')
    for name in value:
        if not isinstance(name, str):
            raise ConfigError(join_key(key, str(name)), 'keys must be strings')
        if name not in allowed:
            # A key with a line break or other control character is shown quoted, so
            # that the error stays one line (found by a fuzzer: a key '\n').
            shown = name if name.isprintable() and name.strip() == name and name else repr(name)
            raise ConfigError(join_key(key, shown),
                              f'unknown key; expected one of {", ".join(allowed)}')
    for name in required:
        if name not in value:
            raise ConfigError(join_key(key, name), 'missing required key')
    return dict(value)


def type_name(value: Any) -> str:
    if value is None:
        return 'nothing (null)'
    if isinstance(value, bool):
        return f'a boolean ({value})'
    if isinstance(value, str):
        return f'a string ({value!r})'
    if isinstance(value, Mapping):
        return 'a mapping'
    if isinstance(value, (list, tuple)):
        return f'a list of {len(value)}'
    return type(value).__name__


def real(value: Any, key: str, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False) -> float:
    """Return a finite float in the given range (numeric strings such as '1e-6' accepted)."""
    if isinstance(value, bool) or value is None:
        raise ConfigError(key, f'expected a number, got {type_name(value)}')
    if isinstance(value, str):
        # PyYAML (YAML 1.1) reads '1e-6' (no dot) as a string; accept it as a number.
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(key, f'expected a number, got {type_name(value)}') from None
    elif isinstance(value, numbers.Real):
        number = float(value)
    else:
        raise ConfigError(key, f'expected a number, got {type_name(value)}')
    if not math.isfinite(number):
        raise ConfigError(key, f'not a finite number ({number})')
    if lo is not None and (number <= lo if lo_open else number < lo):
        raise ConfigError(key, f'must be {">" if lo_open else ">="} {lo:g}, got {number:g}')
    if hi is not None and number > hi:
        raise ConfigError(key, f'must be <= {hi:g}, got {number:g}')
    return number


def integer(value: Any, key: str, *, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(key, f'expected an integer, got {type_name(value)}')
    value = int(value)
    if lo is not None and value < lo:
        raise ConfigError(key, f'must be >= {lo}, got {value}')
    if hi is not None and value > hi:
        raise ConfigError(key, f'must be <= {hi}, got {value}')
    return value


def boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(key, f'expected true or false, got {type_name(value)}')
    return value


def string(value: Any, key: str, choices: Sequence[str] | None = None) -> str:
    if not isinstance(value, str):
        raise ConfigError(key, f'expected a string, got {type_name(value)}')
    if choices is not None and value not in choices:
        raise ConfigError(key, f'unknown value {value!r}; expected one of {", ".join(choices)}')
    return value


def sequence(value: Any, key: str, length: int | None = None, what: str = 'entries') -> list:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(key, f'expected a list, got {type_name(value)}')
    if length is not None and len(value) != length:
        raise ConfigError(key, f'expected {length} {what}, got {len(value)}')
    return list(value)


def vector(value: Any, key: str, length: int | None = None) -> np.ndarray:
    items = sequence(value, key, length, 'numbers')
    return np.array([real(v, join_key(key, k)) for k, v in enumerate(items)], dtype=float)


def matrix(value: Any, key: str, rows: int | None = None, cols: int | None = None,
           symbol: str = '') -> np.ndarray:
    """Read a list of rows; shape errors name the expected shape."""
    r = '?' if rows is None else str(rows)
    c = '?' if cols is None else str(cols)
    label = f' {symbol}' if symbol else ''
    want = f'expected a {r}x{c} matrix{label} (a list of {r} rows of {c} numbers)'
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(key, f'{want}, got {type_name(value)}')
    if rows is not None and len(value) != rows:
        raise ConfigError(key, f'{want}, got {len(value)} rows')
    out = []
    width = cols
    for i, row in enumerate(value):
        if not isinstance(row, (list, tuple)):
            raise ConfigError(join_key(key, i), f'{want}; row is {type_name(row)}')
        if width is None:
            width = len(row)
            c = str(width)
            want = f'expected a {r}x{c} matrix{label} (a list of {r} rows of {c} numbers)'
        if len(row) != width or width == 0:
            raise ConfigError(join_key(key, i), f'{want}; row has {len(row)} numbers')
        out.append([real(v, f'{join_key(key, i)}[{j + 1}]') for j, v in enumerate(row)])
    return np.array(out, dtype=float)


def time_grid(duration: float, step: float) -> np.ndarray:
    count = int(math.floor(duration / step + 1e-9))
    grid = np.arange(count + 1, dtype=float) * step
    if duration - grid[-1] > 1e-9:
        grid = np.append(grid, duration)
    return grid


def expr_error(key: str, exc: Exception) -> ConfigError:
    return ConfigError(key, str(exc))


def time_vector(sources: Any, key: str, size: int,
                constants: Mapping[str, float]) -> VectorFunction:
    items = sequence(sources, key, size, 'expressions')
    for k, src in enumerate(items):
        if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
            raise ConfigError(join_key(key, k),
                              f'expected an expression or a number, got {type_name(src)}')
    try:
        return VectorFunction(items, constants)
    except ExprError as exc:
        # VectorFunction prefixes 'component k: '; point the key at the component.
        text = str(exc)
        if text.startswith('component '):
            num, _, rest = text[len('component '):].partition(': ')
            if num.isdigit():
                raise ConfigError(f'{key}[{num}]', rest) from None
        raise expr_error(key, exc) from None


def per_agent_vectors(value: Any, key: str, n_agents: int, size: int,
                      constants: Sequence[Mapping[str, float]]) -> list[VectorFunction]:
    """Read one shared list of ``size`` expressions or one list per agent."""
    items = sequence(value, key)
    if items and all(isinstance(v, (list, tuple)) for v in items):
        sequence(value, key, n_agents, 'per-agent lists (one per agent)')
        return [time_vector(items[i], join_key(key, i), size, constants[i])
                for i in range(n_agents)]
    return [time_vector(items, key, size, constants[i]) for i in range(n_agents)]


def check_finite_on(fn: VectorFunction, grid: np.ndarray, key: str, what: str) -> None:
    for t in grid:
        try:
            val = fn(float(t))
        except ExprError as exc:
            raise ConfigError(key, f'{what}: {exc}') from None
        if not np.all(np.isfinite(val)):
            raise ConfigError(key, f'{what} is not finite at t={t:.2f} s: {val.tolist()}')


def check_finite_matrix(fn, grid: np.ndarray, key: str) -> None:
    for t in grid:
        try:
            val = fn(float(t))
        except ExprError as exc:
            raise ConfigError(key, str(exc)) from None
        if not np.all(np.isfinite(val)):
            i, j = np.argwhere(~np.isfinite(val))[0]
            raise ConfigError(f'{key}[{i + 1}][{j + 1}]', f'not finite at t={t:.2f} s')
        if fn.is_constant:
            return


def resolve_path(rel: Any, key: str, base_dir: Path) -> Path:
    """Return the path ``rel`` (a non-empty string) relative to ``base_dir``."""
    rel = string(rel, key)
    if not rel.strip():
        raise ConfigError(key, 'expected a file path, got an empty string')
    path = Path(rel).expanduser()
    return path if path.is_absolute() else base_dir / path


def param_value(value: Any, key: str) -> Any:
    """Return numbers (and numeric strings) as checked floats, anything else unchanged."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, str)):
        return value
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return value
    return real(value, key)
