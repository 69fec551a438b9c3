"""The run-time core imports neither cvxpy nor rclpy: offline design is in ft_formation.design."""

import ast
from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]
CORE = REPO / 'ft_formation' / 'core'
FORBIDDEN = ('cvxpy', 'rclpy')


def forbidden_imports(path: Path) -> list:
    """Return ``(line, module)`` of every import of a forbidden package, at any nesting."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found += [(node.lineno, name) for name in names
                  if name.split('.')[0] in FORBIDDEN]
    return found


def test_no_core_file_imports_cvxpy_or_rclpy():
    """Static check of every file under ft_formation/core, lazy imports included."""
    findings = [f'{path.relative_to(REPO)}:{line}: {name}'
                for path in sorted(CORE.rglob('*.py'))
                for line, name in forbidden_imports(path)]
    assert not findings, '\n'.join(findings)


def test_checker_finds_a_nested_import(tmp_path):
    """The static check is not vacuous: a lazy import inside a function is found."""
    bad = tmp_path / 'bad.py'
    bad.write_text('def f():\n    if True:\n        import cvxpy as cp\n    return cp\n\n\n'
                   'def g():\n    from rclpy.node import Node\n    return Node\n')
    assert sorted(forbidden_imports(bad)) == [(3, 'cvxpy'), (8, 'rclpy.node')]


def test_importing_every_core_module_loads_neither():
    """In a fresh interpreter, import every module under ft_formation/core, then look."""
    code = ('import importlib, pkgutil, sys\n'
            'import ft_formation.core as core\n'
            'for info in pkgutil.walk_packages(core.__path__, "ft_formation.core."):\n'
            '    importlib.import_module(info.name)\n'
            f'print(sorted(m for m in {FORBIDDEN!r} if m in sys.modules))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=REPO, check=True)
    assert out.stdout.strip() == '[]', out.stderr


def test_runtime_check_can_fail():
    """The same subprocess check reports cvxpy once something loads it."""
    code = ('import sys\nimport cvxpy\n'
            f'print(sorted(m for m in {FORBIDDEN!r} if m in sys.modules))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=REPO, check=True)
    assert out.stdout.strip() == "['cvxpy']"
