"""
What every offline design needs from a scenario file: its data without the gains it makes.

A design reads the agent model, graph and weights from a scenario and writes gains that the
same scenario may reference (``observer.file``, ``controller.gains.file``): so the file is
loaded with those gains replaced by placeholders (:func:`load_for_design`). The key
readers give the ``design.<key>`` of a bad value, and :func:`gains_target` is where every
design writes its gains.
"""

from __future__ import annotations

import copy
from pathlib import Path
import warnings

from ft_formation.core.errors import ConfigError
import numpy as np

__all__ = ['load_for_design', 'design_matrix', 'positive', 'gains_target', 'plain']


def load_for_design(path: str):
    """
    Load a scenario with placeholder gains, and its ``design:`` mapping.

    Parameters
    ----------
    path : str
        Scenario file.

    Returns
    -------
    scenario : Scenario
        The loaded scenario (a seed 004 controller's gains are zeros, its UIO placed).
    spec : dict
        The ``design:`` mapping.

    Raises
    ------
    ConfigError
        Bad scenario or design section (one line).

    """
    from ft_formation.core.scenario import scenario_from_dict
    import yaml

    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except yaml.YAMLError as exc:
        raise ConfigError('<yaml>', ' '.join(str(exc).split()), path) from None
    if not isinstance(data, dict):
        raise ConfigError('<yaml>', 'expected a mapping at the top level', path)
    data = copy.deepcopy(data)
    spec = data.get('design') or {}
    if not isinstance(spec, dict):
        raise ConfigError('design', 'expected a mapping', path)
    agents = data.get('agents') or {}
    model = agents.get('model') if isinstance(agents, dict) else None
    ctrl = data.get('controller')
    # A controller whose gains a design writes declares their shapes (trait
    # ``design_gains``): they are replaced by zeros, so that a scenario can reference the
    # gains file its own design is about to write.
    shapes = None
    if isinstance(ctrl, dict) and isinstance(ctrl.get('type'), str):
        from ft_formation.core.registry import lookup
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', FutureWarning)   # the loader says it once
            shapes = lookup('controller', ctrl['type'], 'controller.type').traits.get(
                'design_gains')
    if shapes and isinstance(model, dict) and 'B' in model and 'Cy' in model:
        try:
            b = np.atleast_2d(np.asarray(model['B'], dtype=float))
            dims = {'n': b.shape[0], 'q': b.shape[1],
                    'p': np.atleast_2d(np.asarray(model['Cy'], dtype=float)).shape[0]}
        except (TypeError, ValueError):
            dims = None      # the loader reports the bad matrix with its key
        if dims is not None:
            ctrl['gains'] = {name: np.zeros((dims[r], dims[c])).tolist()
                             for name, (r, c) in shapes.items()}
    obs = data.get('observer')
    if isinstance(obs, dict) and obs.get('type') == 'uio':
        for key in ('file', 'H', 'J1'):
            obs.pop(key, None)
        obs['design'] = 'placement'
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)     # zero gains are not Hurwitz
        scenario = scenario_from_dict(data, path)
    return scenario, spec


def design_matrix(spec: dict, key: str, default, cols: int) -> np.ndarray:
    """Return ``design.<key>`` as a finite matrix of ``cols`` columns (ConfigError if not)."""
    value = spec.get(key, default)
    try:
        mat = np.atleast_2d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f'design.{key}', 'expected a matrix of numbers') from None
    if mat.ndim != 2 or mat.shape[1] != cols or not np.all(np.isfinite(mat)):
        raise ConfigError(f'design.{key}', f'expected finite rows of {cols} numbers, got '
                                           f'shape {mat.shape}')
    return mat


def positive(spec: dict, key: str, default: float) -> float:
    """Return ``design.<key>`` as a finite number > 0 (ConfigError if not)."""
    value = spec.get(key, default)
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'design.{key}', f'expected a number, got {value!r}') from None
    if not np.isfinite(val) or val <= 0:
        raise ConfigError(f'design.{key}', f'must be a finite number > 0, got {val}')
    return val


def gains_target(path: str, name: str, spec: dict, out: str | None = None) -> Path:
    """
    Return where a design writes its gains.

    Parameters
    ----------
    path : str
        Scenario file.
    name : str
        Scenario name.
    spec : dict
        Its ``design:`` mapping (``out``: relative to the scenario's directory).
    out : str, optional
        ``--out`` of the command line (relative to the working directory), first.

    Returns
    -------
    Path
        ``out``, else ``design.out``, else ``runs/<name>-gains.yaml``.

    """
    if out:
        return Path(out)
    if spec.get('out'):
        return Path(path).parent / str(spec['out'])
    return Path(f'runs/{name}-gains.yaml')


def plain(value):
    """Return ``value`` with numpy scalars turned into Python numbers (YAML-safe)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
