"""
Gains files: mode-dependent gains written by ``ft-formation design``, read by scenarios.

A gains file is YAML::

    kind: ft_formation/gains
    version: 1
    scenario: seed000_example3          # the scenario it was designed for
    method: seed000_theorem3            # what produced it
    modes:                              # one entry per mode, in the scenario's order
      - {mode: 1, K1: [[...]], K2: [[...]]}
    design: {...}                       # free-form record: gamma, tau_bar, solver, margins

A scenario references it with ``controller.gains: {file: PATH}`` (relative to the
scenario file); the gains then go through the same check as any other gains before a
node uses them.

Seed 004's gains (Liu et al., IEEE TCNS 2018, Theorems 4.1 / 4.2) have a format of their
own, :func:`write_seed004_gains` / :func:`read_seed004_gains`::

    format: ft_formation/seed004-gains-v1
    Kx: [[...]]       # any of Kx, Kg, Ld, Xi (controller) and H, J1 (UIO), lists of rows
    meta: {...}       # free-form record (scenario, theorem, solver, margins)

read by ``controller.gains: {file: PATH}`` of the ``seed004_*`` controllers and by the
UIO's ``observer.file`` (``H``, ``J1``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

KIND = 'ft_formation/gains'
VERSION = 1


def write_gains(path, K1s, K2s, scenario: str, method: str, design: dict | None = None):
    """
    Write mode-dependent gains to ``path``.

    Parameters
    ----------
    path : str or Path
        Output file.
    K1s, K2s : sequence of ndarray, shape (q, n)
        One tracking and one consensus gain per mode (seed 000, Eq. (7)).
    scenario, method : str
        Provenance: the scenario name and the design method.
    design : dict, optional
        JSON/YAML-serialisable record of the design (gamma, margins, solver, ...).

    """
    if len(K1s) != len(K2s):
        raise ValueError(f'{len(K1s)} K1 gains but {len(K2s)} K2 gains')
    doc = {
        'kind': KIND, 'version': VERSION, 'scenario': str(scenario), 'method': str(method),
        'modes': [{'mode': m + 1, 'K1': np.asarray(k1, dtype=float).tolist(),
                   'K2': np.asarray(k2, dtype=float).tolist()}
                  for m, (k1, k2) in enumerate(zip(K1s, K2s))],
        'design': design or {},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + '.tmp')
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False, width=99), encoding='utf-8')
    tmp.replace(path)


def read_gains(path) -> tuple[list, list, dict]:
    """
    Read a gains file.

    Returns
    -------
    K1s, K2s : list of ndarray
        Per mode, in mode order.
    meta : dict
        ``scenario``, ``method`` and ``design`` of the file.

    Raises
    ------
    ValueError
        With a one-line reason naming the offending entry.

    """
    with open(path, encoding='utf-8') as stream:
        doc = yaml.safe_load(stream)
    if not isinstance(doc, dict) or doc.get('kind') != KIND:
        raise ValueError(f'not a gains file (kind must be {KIND!r})')
    if doc.get('version') != VERSION:
        raise ValueError(f'unsupported gains file version {doc.get("version")!r}')
    modes = doc.get('modes')
    if not isinstance(modes, list) or not modes:
        raise ValueError('modes: must be a non-empty list')
    K1s, K2s = [], []
    for k, entry in enumerate(modes, start=1):
        if not isinstance(entry, dict) or entry.get('mode') != k:
            raise ValueError(f'modes[{k}]: entries must be in mode order with mode: {k}')
        for name, out in (('K1', K1s), ('K2', K2s)):
            value = np.asarray(entry.get(name), dtype=float)
            if value.ndim != 2 or not np.all(np.isfinite(value)):
                raise ValueError(f'modes[{k}].{name}: must be a finite matrix')
            out.append(value)
    meta = {key: doc.get(key) for key in ('scenario', 'method', 'design')}
    return K1s, K2s, meta


# ----------------------------------------------------------------------- seed 004
#: ``format`` of a seed 004 gains file.
SEED004_FORMAT = 'ft_formation/seed004-gains-v1'
#: Matrices a seed 004 gains file may hold (seed 004, Theorems 4.1 and 4.2): the state
#: feedback ``Kx``, the constant coupling ``Kg`` (Eq. (12)), the adaptive coupling ``Ld``
#: and ``Xi`` (Eqs. (21)-(22)), the UIO's design unknowns ``H`` and ``J1`` (Eq. (4)).
SEED004_KEYS = ('Kx', 'Kg', 'Ld', 'Xi', 'H', 'J1')


def _seed004_matrix(value, name: str) -> np.ndarray:
    """Return ``value`` as a finite 2-D float matrix or raise ValueError naming ``name``."""
    if not isinstance(value, (list, tuple)) or not value or not all(
            isinstance(row, (list, tuple)) and row for row in value):
        raise ValueError(f'{name}: must be a matrix (a non-empty list of non-empty rows)')
    if len({len(row) for row in value}) != 1:
        raise ValueError(f'{name}: rows of different lengths')
    try:
        mat = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name}: entries must be numbers') from None
    if not np.all(np.isfinite(mat)):
        raise ValueError(f'{name}: entries must be finite')
    return mat


def write_seed004_gains(path, gains: dict, meta: dict | None = None) -> None:
    """
    Write seed 004 gains to ``path`` (YAML, ``format: ft_formation/seed004-gains-v1``).

    Parameters
    ----------
    path : str or Path
        Output file (parent directories are created; written atomically).
    gains : dict
        Some of ``Kx``, ``Kg``, ``Ld``, ``Xi``, ``H``, ``J1`` (array_like matrices).
    meta : dict, optional
        Free YAML-serialisable record (scenario, theorem, solver, margins, ...).

    Raises
    ------
    ValueError
        An unknown key, no gains at all, or a matrix that is not 2-D and finite.

    """
    unknown = sorted(set(gains) - set(SEED004_KEYS))
    if unknown:
        raise ValueError(f'{unknown[0]}: unknown gain; expected some of '
                         f'{", ".join(SEED004_KEYS)}')
    if not gains:
        raise ValueError('gains: at least one of ' + ', '.join(SEED004_KEYS) + ' is needed')
    if meta is not None and not isinstance(meta, dict):
        raise ValueError('meta: must be a mapping')
    doc = {'format': SEED004_FORMAT}
    for key in SEED004_KEYS:
        if key in gains:
            mat = np.atleast_2d(np.asarray(gains[key], dtype=float))
            doc[key] = _seed004_matrix(mat.tolist(), key).tolist()
    doc['meta'] = dict(meta or {})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + '.tmp')
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False, width=99), encoding='utf-8')
    tmp.replace(path)


def read_seed004_gains(path) -> tuple[dict, dict]:
    """
    Read a seed 004 gains file written by :func:`write_seed004_gains`.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    gains : dict
        The matrices present (``Kx``, ``Kg``, ``Ld``, ``Xi``, ``H``, ``J1``), as float
        arrays.
    meta : dict
        The file's ``meta`` mapping (``{}`` when absent).

    Raises
    ------
    OSError
        The file cannot be read.
    ValueError
        With a one-line reason naming the offending key (also for malformed YAML).

    """
    with open(path, encoding='utf-8') as stream:
        try:
            doc = yaml.safe_load(stream)
        except yaml.YAMLError as exc:
            raise ValueError('invalid YAML: ' + ' '.join(str(exc).split())) from None
    if not isinstance(doc, dict) or doc.get('format') != SEED004_FORMAT:
        raise ValueError(f'format: must be {SEED004_FORMAT!r}')
    unknown = sorted(str(k) for k in doc if k not in SEED004_KEYS + ('format', 'meta'))
    if unknown:
        raise ValueError(f'{unknown[0]}: unknown key; expected format, meta, '
                         + ', '.join(SEED004_KEYS))
    gains = {key: _seed004_matrix(doc[key], key) for key in SEED004_KEYS if key in doc}
    if not gains:
        raise ValueError('no gains: expected some of ' + ', '.join(SEED004_KEYS))
    meta = doc.get('meta')
    if meta is None:
        meta = {}
    if not isinstance(meta, dict):
        raise ValueError('meta: must be a mapping')
    return gains, meta
