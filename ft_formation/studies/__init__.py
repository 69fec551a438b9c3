"""
Paper studies: one folder per paper, apart from the library.

A study is a subpackage ``ft_formation/studies/<name>/`` whose ``__init__.py`` defines
``STUDY`` (a :class:`Study`): the paper it reproduces (:class:`Paper`), its cases, the
folder of its scenarios (``scenarios/``, with their gains files) and the function that
writes a case's report. Its scenarios, case data, printed gains and report code live in
that folder; the library (``ft_formation/core``, ``ft_formation/design``) never imports a
study. A new study is a new folder: :func:`studies` finds every subpackage with a
``STUDY``.

``ft-formation studies`` lists them; ``ft-formation reproduce STUDY [--case C] [--ros]
[--out DIR]`` writes the reports (:func:`reproduce`). With ``--ros`` the scenarios a case
runs over ROS go through ``scripts/run_formation.sh`` first (one process per agent), and
the report compares the bags with the offline engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import importlib
import os
from pathlib import Path
import pkgutil
import subprocess
from typing import Callable

from ft_formation.core.errors import ConfigError

__all__ = ['Options', 'Paper', 'RunFailed', 'Study', 'find', 'reproduce', 'run_script',
           'studies', 'study_of_scenario']


class RunFailed(RuntimeError):
    """A ROS run of a case did not complete (its logs say why)."""


@dataclass(frozen=True)
class Paper:
    """
    The paper a study reproduces.

    Attributes
    ----------
    authors : tuple of str
        Authors as printed ("H. Yu", ...).
    title, venue : str
        Title; journal with volume, issue and article (or pages).
    year : int
        Year of publication.
    doi : str or None
        DOI where there is one.
    note : str
        Anything else a reader needs to find it (e.g. a grant number).

    """

    authors: tuple
    title: str
    venue: str
    year: int
    doi: str | None = None
    note: str = ''

    def reference(self) -> str:
        """Return the reference on one line: authors, year, title, venue, DOI."""
        who = (', '.join(self.authors) if len(self.authors) <= 3
               else f'{self.authors[0]} et al.')
        text = f'{who} ({self.year}). {self.title}. {self.venue}.'
        if self.doi:
            text += f' doi:{self.doi}'
        if self.note:
            text += f' {self.note}'
        return text


@dataclass(frozen=True)
class Options:
    """
    How to reproduce a case (``ft-formation reproduce`` flags).

    Attributes
    ----------
    duration : float or None
        Shorter runs (s); None: the scenarios' own.
    search : bool
        Also run the slow searches / solver calls the study has (minutes).
    design, verify : bool
        Include the design section and the gain verification (certificates).
    progress : callable
        Line printer.

    """

    duration: float | None = None
    search: bool = False
    design: bool = True
    verify: bool = True
    progress: Callable[[str], None] = print


@dataclass(frozen=True)
class Study:
    """
    One paper study.

    Attributes
    ----------
    name : str
        What ``ft-formation reproduce NAME`` takes (first author and year).
    paper : Paper
        The paper.
    summary : str
        One line: what the study reproduces.
    cases : dict
        Case name -> ``{variant: scenario file name}``; the first variant is the case's
        main scenario, and every variant listed runs over ROS with ``--ros``.
    report : callable
        ``report(study, case, out, bags, options) -> Path``: writes the case's report from
        offline runs and the given ROS bags (``{variant: bag path}``).
    directory : pathlib.Path
        The study's folder (its scenarios are in ``scenarios/``).

    """

    name: str
    paper: Paper
    summary: str
    cases: dict
    report: Callable
    directory: Path = field(default=Path('.'))

    def scenario(self, case: str, variant: str | None = None) -> Path:
        """
        Return the scenario file of a case's variant (default: its main one).

        The checkout's copy when there is one (``FT_REPO``, set by ``scripts/setup.sh``):
        the installed command then names, and runs, the file the user can open and edit.
        """
        files = self.cases[case]
        name = files[variant or next(iter(files))]
        checkout = os.environ.get('FT_REPO')
        if checkout:
            mine = (Path(checkout) / 'ft_formation' / 'studies' / self.directory.name
                    / 'scenarios' / name)
            if mine.is_file():
                return mine
        return self.directory / 'scenarios' / name

    def case_of(self, scenario: Path) -> tuple[str, str] | None:
        """
        Return ``(case, variant)`` of the scenario file (None: not this study's).

        The file is this study's when it is ``<study folder>/scenarios/<case file>`` of this
        study: the checkout's copy or the installed one (``ft-formation`` runs the installed
        package, whose study folder is not the checkout's).
        """
        parts = Path(scenario).resolve().parts[-3:]
        for case, files in self.cases.items():
            for variant, name in files.items():
                if parts == (self.directory.name, 'scenarios', name):
                    return case, variant
        return None


def studies() -> list[Study]:
    """Return every study under ``ft_formation/studies/``, sorted by name."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        if not info.ispkg:
            continue
        module = importlib.import_module(f'{__name__}.{info.name}')
        study = getattr(module, 'STUDY', None)
        if isinstance(study, Study):
            found.append(study)
    return sorted(found, key=lambda s: s.name)


def find(name: str) -> Study:
    """Return the study ``name``; ConfigError (key ``STUDY``) listing the known ones."""
    known = studies()
    for study in known:
        if study.name == name:
            return study
    raise ConfigError('STUDY', f'unknown study {name!r}; expected one of '
                      f'{", ".join(s.name for s in known)} (ft-formation studies)')


def study_of_scenario(path: Path) -> tuple[Study, str, str] | None:
    """Return ``(study, case, variant)`` of a study's scenario file, None for another."""
    for study in studies():
        found = study.case_of(path)
        if found is not None:
            return (study,) + found
    return None


def run_script(name: str) -> Path:
    """
    Return ``scripts/NAME`` of this checkout (``FT_REPO``) or of the installed share.

    ``scripts/setup.sh`` exports ``FT_REPO``; without it (an installed package run
    outside the checkout) the copy under the package's share directory is used.
    """
    candidates = []
    if os.environ.get('FT_REPO'):
        candidates.append(Path(os.environ['FT_REPO']) / 'scripts' / name)
    candidates.append(Path(__file__).resolve().parents[2] / 'scripts' / name)
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('ft_formation')) / 'scripts' / name)
    except Exception:  # noqa: BLE001 - no ament index: the checkout's copy or nothing
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError('--ros', f'cannot find scripts/{name} (set FT_REPO to the checkout)')


def run_over_ros(scenario: Path, out: Path, duration: float | None,
                 progress: Callable[[str], None]) -> Path:
    """Run one scenario through ``scripts/run_formation.sh``; return its bag directory."""
    command = ['bash', str(run_script('run_formation.sh')), '--scenario', str(scenario),
               '--out', str(out)]
    if duration:
        command += ['--duration', f'{duration:g}']
    progress(f'over ROS: {" ".join(command[1:])}')
    proc = subprocess.run(command, check=False)
    if proc.returncode != 0:
        raise RunFailed(f'run_formation.sh failed for {scenario} (exit {proc.returncode}); '
                        f'logs in {out}/logs')
    return out / 'bag'


def reproduce(study: Study, cases, out: Path | None, ros: bool, bags: dict | None,
              options: Options) -> list[Path]:
    """
    Write the reports of ``cases`` of ``study``; return their paths.

    Parameters
    ----------
    study : Study
        The study.
    cases : sequence of str
        Cases to reproduce (each a key of ``study.cases``).
    out : pathlib.Path or None
        Root of the outputs (default ``runs/<study>``); case ``c`` goes to ``out/c``.
    ros : bool
        Run every variant of each case over ROS first and compare.
    bags : dict or None
        Bags already recorded, ``{variant: path}`` (only with one case).
    options : Options
        Run options.

    Raises
    ------
    ConfigError
        Unknown case.

    """
    for case in cases:
        if case not in study.cases:
            raise ConfigError('--case', f'unknown case {case!r} of {study.name}; expected one '
                              f'of {", ".join(study.cases)}')
    root = Path(out or f'runs/{study.name}')
    written = []
    for case in cases:
        target = root / case if len(cases) > 1 or out is None else root
        case_bags = dict(bags or {})
        if ros:
            for variant in study.cases[case]:
                scenario = study.scenario(case, variant)
                case_bags[variant] = run_over_ros(scenario, target / f'ros_{variant}',
                                                  options.duration, options.progress)
        options.progress(f'{study.name} {case}: report')
        written.append(study.report(study, case, target, case_bags, options))
    return written
