"""Check docstrings with ament_pep257 (the ROS 2 docstring conventions)."""

from pathlib import Path

from ament_pep257.main import main
import pytest

REPO = Path(__file__).resolve().parents[1]
EXCLUDES = [str(REPO / d) for d in ('.venv', '.ws', 'build', 'install', 'log', 'runs')]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    """Fail on any docstring finding in the package or its tests."""
    monkeypatch.chdir(REPO)
    assert main(argv=['.', 'test', '--exclude', *EXCLUDES]) == 0, 'pep257 findings above'
