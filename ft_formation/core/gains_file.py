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
