"""Lint the package with ament_flake8, using the settings a Jazzy build farm applies."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

REPO = Path(__file__).resolve().parents[1]
# The venv, the colcon workspace and run outputs are not ours to lint.
EXCLUDES = [str(REPO / d) for d in ('.venv', '.ws', 'build', 'install', 'log', 'runs')]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    """Report every flake8 finding of the repository (ament's configuration)."""
    monkeypatch.chdir(REPO)
    rc, errors = main_with_errors(argv=['--exclude', *EXCLUDES])
    assert rc == 0, f'{len(errors)} flake8 findings:\n' + '\n'.join(errors)
