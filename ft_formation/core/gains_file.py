"""
Gains files: the gains ``ft-formation design`` writes and scenarios read.

One format, version 2 (:func:`write_gains_file`, :func:`read_gains_file`)::

    format: ft_formation/gains
    version: 2
    kind: delayed_consensus_tracker     # the method the gains are for (controller or
                                        # observer name: output_coupled_constant, uio, ...)
    scenario: yu2024_example3           # the scenario it was designed for
    method: delayed_consensus_hinf_uncertain_faults   # the design that produced it
    modes:                              # per-mode matrices, in the scenario's mode order
      - {mode: 1, K1: [[...]], K2: [[...]]}
    meta: {...}                         # free-form record: gamma, solver, margins, ...

or, for gains that do not depend on the mode, named matrices instead of ``modes``::

    gains: {Kx: [[...]], Kg: [[...]], H: [[...]], J1: [[...]]}

A scenario references a file with ``controller.gains: {file: PATH}`` or ``observer.file``
(relative to the scenario file); the gains then go through the same check as any other
gains before a node uses them. One file may serve two readers: an output-coupled design
writes the controller's ``Kx, Kg`` (or ``Kx, Ld, Xi``) and its UIO's ``H, J1`` together.

The reader also reads the two formats before version 2, exactly as before:

* version 1 (``kind: ft_formation/gains``, ``version: 1``): ``scenario``, ``method``,
  ``modes`` with ``K1``, ``K2`` per mode, and the record under ``design``;
* ``format: ft_formation/seed004-gains-v1``: any of ``Kx, Kg, Ld, Xi, H, J1`` at the top
  level and the record (with ``scenario`` and ``method``) under ``meta``.

Neither says which method its gains are for (:attr:`GainsFile.kind` is ``None``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import yaml

__all__ = ['FORMAT', 'VERSION', 'GainsFile', 'read_gains_file', 'write_gains_file']

#: ``format`` and ``version`` of the files written now.
FORMAT = 'ft_formation/gains'
VERSION = 2
#: Version 1 said ``kind: ft_formation/gains`` and ``version: 1`` (per-mode ``K1, K2``).
V1_KIND = 'ft_formation/gains'
V1_VERSION = 1
#: ``format`` of the seed 004 files before version 2.
NAMED_V1_FORMAT = 'ft_formation/seed004-gains-v1'
#: Matrices a seed004-gains-v1 file may hold (seed 004, Theorems 4.1 and 4.2): the state
#: feedback ``Kx``, the constant coupling ``Kg`` (Eq. (12)), the adaptive coupling ``Ld``
#: and ``Xi`` (Eqs. (21)-(22)), the UIO's design unknowns ``H`` and ``J1`` (Eq. (4)).
NAMED_V1_KEYS = ('Kx', 'Kg', 'Ld', 'Xi', 'H', 'J1')
#: Top-level keys of a version-2 file.
_KEYS = ('format', 'version', 'kind', 'scenario', 'method', 'gains', 'modes', 'meta')


@dataclass(frozen=True)
class GainsFile:
    """
    What a gains file holds, whatever its version.

    Attributes
    ----------
    kind : str or None
        The method the gains are for (a controller or observer name); ``None`` for the
        formats before version 2, which do not say.
    gains : dict of str to ndarray
        Named matrices (``{}`` in a per-mode file).
    modes : tuple of dict of str to ndarray
        Named matrices per mode, in mode order (``()`` in a file of named matrices).
    meta : dict
        The free-form design record (version 1: its ``design``; seed004-gains-v1: its
        ``meta``, which also holds ``scenario`` and ``method``).
    scenario, method : str or None
        The scenario the gains were designed for and the design that produced them.
    version : str
        Which format the file had: ``'ft_formation/gains v2'``, ``'ft_formation/gains v1'``
        or ``'ft_formation/seed004-gains-v1'``.

    """

    kind: str | None
    gains: dict = field(default_factory=dict)
    modes: tuple = ()
    meta: dict = field(default_factory=dict)
    scenario: str | None = None
    method: str | None = None
    version: str = f'{FORMAT} v{VERSION}'

    def per_mode(self, name: str) -> list:
        """
        Return the matrix ``name`` of every mode, in mode order.

        Raises
        ------
        ValueError
            The file has no modes, or a mode has no ``name``.

        """
        if not self.modes:
            raise ValueError(f'modes: the file has no per-mode gains (it has '
                             f'{", ".join(self.gains) or "none"})')
        for k, entry in enumerate(self.modes, start=1):
            if name not in entry:
                raise ValueError(f'modes[{k}]: no {name}')
        return [entry[name] for entry in self.modes]

    @property
    def record(self) -> dict:
        """Return ``meta`` with the ``scenario`` and ``method`` the file names (if any)."""
        named = {key: value for key, value in (('scenario', self.scenario),
                                               ('method', self.method)) if value is not None}
        return {**named, **self.meta}


def _matrix(value, name: str) -> np.ndarray:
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


def _matrix_names(names, where: str) -> None:
    """Raise ValueError unless every matrix name under ``where`` is an identifier."""
    for name in names:
        # 'mode' is the mode number of a per-mode entry, not a matrix.
        if not isinstance(name, str) or not name.isidentifier() or name == 'mode':
            raise ValueError(f'{where}.{name}: a matrix name must be an identifier other '
                             f'than mode')


def _meta(doc: dict) -> dict:
    """Return the ``meta`` mapping of a document (``{}`` when absent)."""
    meta = doc.get('meta')
    if meta is None:
        return {}
    if not isinstance(meta, dict):
        raise ValueError('meta: must be a mapping')
    return meta


def _optional_text(doc: dict, key: str) -> str | None:
    """Return ``doc[key]`` if it is a string or absent; raise ValueError otherwise."""
    value = doc.get(key)
    if value is not None and not isinstance(value, str):
        raise ValueError(f'{key}: must be a string')
    return value


def write_gains_file(path, kind: str, *, gains: Mapping | None = None,
                     modes: Sequence[Mapping] | None = None, scenario: str | None = None,
                     method: str | None = None, meta: Mapping | None = None) -> None:
    """
    Write a version-2 gains file (YAML; parent directories made; written atomically).

    Parameters
    ----------
    path : str or Path
        Output file.
    kind : str
        The method the gains are for (``delayed_consensus_tracker``,
        ``output_coupled_constant``, ``uio``, ...); its reader may check it.
    gains : mapping of str to array_like, optional
        Named matrices that do not depend on the mode.
    modes : sequence of mapping of str to array_like, optional
        Named matrices per mode, in the scenario's mode order. Exactly one of ``gains`` and
        ``modes`` is given.
    scenario, method : str, optional
        Provenance: the scenario name and the design method.
    meta : mapping, optional
        YAML-serialisable record of the design (gamma, margins, solver, ...).

    Raises
    ------
    ValueError
        With a one-line reason naming the offending entry: no ``kind``, both or neither of
        ``gains`` and ``modes``, a bad matrix name, a matrix that is not 2-D and finite.

    """
    if not isinstance(kind, str) or not kind:
        raise ValueError('kind: must name the method the gains are for')
    if (gains is None) == (modes is None):
        raise ValueError('gains: give named matrices (gains) or per-mode ones (modes), '
                         'exactly one')
    if meta is not None and not isinstance(meta, Mapping):
        raise ValueError('meta: must be a mapping')

    def plain(mats: Mapping, where: str) -> dict:
        if not isinstance(mats, Mapping) or not mats:
            raise ValueError(f'{where}: at least one matrix is needed')
        _matrix_names(mats, where)
        return {name: _matrix(np.atleast_2d(np.asarray(value, dtype=float)).tolist(),
                              f'{where}.{name}').tolist() for name, value in mats.items()}

    doc = {'format': FORMAT, 'version': VERSION, 'kind': kind,
           'scenario': None if scenario is None else str(scenario),
           'method': None if method is None else str(method)}
    if gains is not None:
        doc['gains'] = plain(gains, 'gains')
    else:
        if isinstance(modes, Mapping) or not modes:
            raise ValueError('modes: must be a non-empty list (one entry per mode)')
        doc['modes'] = [{'mode': k, **plain(entry, f'modes[{k}]')}
                        for k, entry in enumerate(modes, start=1)]
    doc['meta'] = dict(meta or {})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + '.tmp')
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False, width=99), encoding='utf-8')
    tmp.replace(path)


def read_gains_file(path, accept: Sequence[str] | None = None) -> GainsFile:
    """
    Read a gains file of any version.

    Parameters
    ----------
    path : str or Path
        The file.
    accept : sequence of str, optional
        The ``kind`` values the caller reads; a file that names another kind is an error.
        Files before version 2 name no kind and pass.

    Returns
    -------
    GainsFile
        Its matrices, record and provenance.

    Raises
    ------
    OSError
        The file cannot be read.
    ValueError
        With a one-line reason naming the offending key (also for malformed YAML and for a
        kind not in ``accept``).

    """
    with open(path, encoding='utf-8') as stream:
        try:
            doc = yaml.safe_load(stream)
        except yaml.YAMLError as exc:
            raise ValueError('invalid YAML: ' + ' '.join(str(exc).split())) from None
    if isinstance(doc, dict) and doc.get('format') == FORMAT:
        found = _read_v2(doc)
    elif isinstance(doc, dict) and doc.get('format') == NAMED_V1_FORMAT:
        found = _read_named_v1(doc)
    elif isinstance(doc, dict) and 'format' not in doc and doc.get('kind') == V1_KIND:
        found = _read_v1(doc)
    else:
        raise ValueError(f'format: not a gains file (expected format: {FORMAT}, version '
                         f'{VERSION})')
    if accept is not None and found.kind is not None and found.kind not in accept:
        raise ValueError(f'kind: the gains are for {found.kind!r}, not for '
                         f'{" or ".join(repr(k) for k in accept)}')
    return found


def _read_v2(doc: dict) -> GainsFile:
    """Check and return a version-2 document."""
    unknown = sorted(str(k) for k in doc if k not in _KEYS)
    if unknown:
        raise ValueError(f'{unknown[0]}: unknown key; expected {", ".join(_KEYS)}')
    if doc.get('version') != VERSION:
        raise ValueError(f'version: unsupported gains file version {doc.get("version")!r} '
                         f'(expected {VERSION})')
    kind = doc.get('kind')
    if not isinstance(kind, str) or not kind:
        raise ValueError('kind: must name the method the gains are for')
    if ('gains' in doc) == ('modes' in doc):
        raise ValueError('gains: give named matrices (gains) or per-mode ones (modes), '
                         'exactly one')
    gains, modes = {}, []
    if 'gains' in doc:
        if not isinstance(doc['gains'], dict) or not doc['gains']:
            raise ValueError('gains: must be a non-empty mapping of matrices')
        _matrix_names(doc['gains'], 'gains')
        gains = {name: _matrix(value, f'gains.{name}') for name, value in doc['gains'].items()}
    else:
        if not isinstance(doc['modes'], list) or not doc['modes']:
            raise ValueError('modes: must be a non-empty list')
        for k, entry in enumerate(doc['modes'], start=1):
            if not isinstance(entry, dict) or entry.get('mode') != k:
                raise ValueError(f'modes[{k}]: entries must be in mode order with mode: {k}')
            names = [name for name in entry if name != 'mode']
            if not names:
                raise ValueError(f'modes[{k}]: no matrices')
            _matrix_names(names, f'modes[{k}]')
            modes.append({name: _matrix(entry[name], f'modes[{k}].{name}') for name in names})
    meta = _meta(doc)
    return GainsFile(kind=kind, gains=gains, modes=tuple(modes), meta=meta,
                     scenario=_optional_text(doc, 'scenario'),
                     method=_optional_text(doc, 'method'))


def _read_v1(doc: dict) -> GainsFile:
    """Check and return a version-1 document (per-mode ``K1, K2``), as its reader did."""
    if doc.get('version') != V1_VERSION:
        raise ValueError(f'unsupported gains file version {doc.get("version")!r}')
    modes = doc.get('modes')
    if not isinstance(modes, list) or not modes:
        raise ValueError('modes: must be a non-empty list')
    out = []
    for k, entry in enumerate(modes, start=1):
        if not isinstance(entry, dict) or entry.get('mode') != k:
            raise ValueError(f'modes[{k}]: entries must be in mode order with mode: {k}')
        mats = {}
        for name in ('K1', 'K2'):
            value = np.asarray(entry.get(name), dtype=float)
            if value.ndim != 2 or not np.all(np.isfinite(value)):
                raise ValueError(f'modes[{k}].{name}: must be a finite matrix')
            mats[name] = value
        out.append(mats)
    design = doc.get('design')
    return GainsFile(kind=None, modes=tuple(out),
                     meta=design if isinstance(design, dict) else {},
                     scenario=doc.get('scenario'), method=doc.get('method'),
                     version=f'{V1_KIND} v{V1_VERSION}')


def _read_named_v1(doc: dict) -> GainsFile:
    """Check and return a seed004-gains-v1 document, as its reader did."""
    unknown = sorted(str(k) for k in doc if k not in NAMED_V1_KEYS + ('format', 'meta'))
    if unknown:
        raise ValueError(f'{unknown[0]}: unknown key; expected format, meta, '
                         + ', '.join(NAMED_V1_KEYS))
    gains = {key: _matrix(doc[key], key) for key in NAMED_V1_KEYS if key in doc}
    if not gains:
        raise ValueError('no gains: expected some of ' + ', '.join(NAMED_V1_KEYS))
    meta = _meta(doc)
    return GainsFile(kind=None, gains=gains, meta=meta, scenario=meta.get('scenario'),
                     method=meta.get('method'), version=NAMED_V1_FORMAT)


def read_gains_at(value, key: str, base_dir, accept: Sequence[str] | None = None,
                  needed: Sequence[str] = (), reader: str = '') -> tuple[GainsFile, Path]:
    """
    Read the gains file a scenario names at ``key`` (relative to ``base_dir``).

    The one reader behind every ``...: {file: PATH}`` of a method's section: a missing or
    unreadable file, a malformed one, a ``kind`` not in ``accept`` or a missing named
    matrix in ``needed`` is a :class:`~ft_formation.core.errors.ConfigError` at ``key``.

    Parameters
    ----------
    value : Any
        The scenario's path value.
    key : str
        Its dotted key.
    base_dir : path
        The scenario's folder.
    accept : sequence of str, optional
        See :func:`read_gains_file`.
    needed : sequence of str
        Named matrices the reader needs (``gains``).
    reader : str
        Who needs them, for the message (``'output_coupled_constant'``).

    Returns
    -------
    tuple
        The file and its resolved path.

    """
    from ft_formation.core import fields
    from ft_formation.core.errors import ConfigError
    path = fields.resolve_path(value, key, base_dir)
    try:
        found = read_gains_file(path, accept=accept)
    except OSError as exc:
        raise ConfigError(key, f'cannot read gains file {path}: '
                          f'{exc.strerror or exc}') from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(key, f'gains file {path}: {exc}') from None
    for name in needed:
        if name not in found.gains:
            raise ConfigError(key, f'gains file {path} has no {name} (needed by {reader})')
    return found, path
