"""
Registry of the offline designs that ``ft-formation design SCENARIO`` can run.

Each design method registers a name (the scenario's ``design.method``), a one-line summary,
the paper it implements, the command-line options it understands and a function
``run(scenario_path, args) -> exit code`` (0 written, 1 infeasible with one line and no
file, ConfigError for bad input). The CLI dispatches through :func:`lookup` and never
branches on a method's name. The design modules are imported on first use (they need
cvxpy), so importing this module is cheap.
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib
from typing import Callable

from ft_formation.core.errors import ConfigError

__all__ = ['DesignMethod', 'register', 'lookup', 'methods', 'out_and_lines',
           'DEFAULT_METHOD']

#: ``design.method`` of a scenario that names none (the historical default).
DEFAULT_METHOD = 'seed000_theorem1'
#: Modules whose import registers their designs.
_MODULES = ('ft_formation.design.delayed_consensus_scenario',
            'ft_formation.design.output_coupled_ftc_scenario',
            'ft_formation.design.uio_lmi_scenario')
_REGISTRY: dict[str, 'DesignMethod'] = {}


@dataclass(frozen=True)
class DesignMethod:
    """
    One registered offline design.

    Attributes
    ----------
    name : str
        The ``design.method`` that selects it.
    summary : str
        One line: what it designs and how.
    paper : str
        The paper (and theorem) it implements.
    run : callable
        ``run(scenario_path, args) -> int``; ``args`` is the parsed command line.
    family : str
        Short name of the paper for messages (``'seed 000'``).
    options : tuple of str
        Names of the optional command-line options (``args`` attributes) it reads; any
        other one given is bad input.

    """

    name: str
    summary: str
    paper: str
    run: Callable
    family: str
    options: tuple = ()


def register(name: str, summary: str, paper: str, run: Callable, family: str,
             options: tuple = ()) -> None:
    """
    Register a design method under ``name``.

    Parameters
    ----------
    name, summary, paper, run, family, options
        See :class:`DesignMethod`.

    Raises
    ------
    ValueError
        ``name`` is already registered.

    """
    if name in _REGISTRY:
        raise ValueError(f'design method {name!r} is already registered')
    _REGISTRY[name] = DesignMethod(name, summary, paper, run, family, tuple(options))


def out_and_lines(run: Callable) -> Callable:
    """
    Adapt ``run(path, out, say) -> int`` to the registry's ``run(path, args) -> int``.

    Parameters
    ----------
    run : callable
        A design that takes the gains file ``out`` (``args.out``) and a line printer.

    Returns
    -------
    callable
        ``run(path, args)``: lines go to stdout; a ConfigError without a file gets
        ``path``.

    """
    def run_from_cli(path: str, args) -> int:
        try:
            return run(path, args.out, lambda line: print(line, flush=True))
        except ConfigError as err:
            raise (err if err.file else err.with_file(path)) from None
    return run_from_cli


def _load() -> None:
    for module in _MODULES:
        importlib.import_module(module)


def methods() -> list[DesignMethod]:
    """Return every registered design method, sorted by name."""
    _load()
    return [_REGISTRY[name] for name in sorted(_REGISTRY)]


def lookup(name: str | None, file: str | None = None) -> DesignMethod:
    """
    Return the design method ``name`` (``None``: :data:`DEFAULT_METHOD`).

    Parameters
    ----------
    name : str or None
        A scenario's ``design.method``.
    file : str, optional
        The scenario file, for the error.

    Raises
    ------
    ConfigError
        ``design.method`` names no registered design.

    """
    _load()
    key = DEFAULT_METHOD if name is None else name
    if not isinstance(key, str) or key not in _REGISTRY:
        raise ConfigError('design.method', f'expected one of {", ".join(sorted(_REGISTRY))}, '
                                           f'got {name!r}', file)
    return _REGISTRY[key]
