"""
``package.xml`` declares exactly what the code uses.

The ROS packages the code imports (``rclpy``, ``*_msgs``, ``ament_index_python``,
``rcl_interfaces``) or names in ``msg_schemas/`` must be ``exec_depend``s, and every ROS
``exec_depend`` must be used; every ``python3-*`` key must match an imported module.
"""

import ast
from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

REPO = Path(__file__).resolve().parents[1]
#: rosdep key -> the module it provides.
PYTHON_KEYS = {'python3-numpy': 'numpy', 'python3-scipy': 'scipy', 'python3-yaml': 'yaml',
               'python3-matplotlib': 'matplotlib', 'python3-filterpy-pip': 'filterpy'}


def _is_ros(module: str) -> bool:
    return (module.endswith('_msgs') or module in ('rclpy', 'ament_index_python',
                                                   'rcl_interfaces'))


def used_modules(root: Path = REPO / 'ft_formation') -> set:
    """Return the top-level modules imported anywhere under ``root`` (any nesting)."""
    found = set()
    for path in root.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                found.add(node.module.split('.')[0])
    for path in (REPO / 'msg_schemas').glob('*.yaml'):
        found |= set(re.findall(r'\b([a-z_]+_msgs)/msg/', path.read_text()))
    return found


def declared(tag: str = 'exec_depend') -> set:
    """Return the ``tag`` entries of package.xml."""
    return {e.text.strip() for e in ElementTree.parse(REPO / 'package.xml').getroot().iter(tag)}


def mismatches(used: set, deps: set) -> list:
    """Return one line per undeclared or unused dependency."""
    ros_used = {m for m in used if _is_ros(m)}
    ros_declared = {d for d in deps if not d.startswith('python3-')}
    lines = [f'imported but not declared: {m}' for m in sorted(ros_used - ros_declared)]
    lines += [f'declared but not used: {d}' for d in sorted(ros_declared - ros_used)]
    for key in sorted(d for d in deps if d.startswith('python3-')):
        if PYTHON_KEYS.get(key) not in used:
            lines.append(f'declared but not used: {key}')
    return lines


def test_package_xml_declares_exactly_what_the_code_uses():
    assert mismatches(used_modules(), declared()) == []


def test_the_check_sees_a_missing_and_an_unused_dependency():
    used, deps = used_modules(), declared()
    assert mismatches(used | {'tf2_msgs'}, deps) == ['imported but not declared: tf2_msgs']
    assert mismatches(used, deps | {'geometry_msgs'}) == ['declared but not used: geometry_msgs']
    assert mismatches(used - {'filterpy'}, deps) == ['declared but not used: python3-filterpy-pip']
