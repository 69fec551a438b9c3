"""
The topic contracts in ``msg_schemas/``, read by the code (one source of truth).

Every node takes its topic names, message types, QoS and the list of drop reasons from
these files, and the telemetry vector layout from their ``labels`` sections; a test proves
that what the nodes do matches them.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import yaml

SCHEMA_NAMES = (
    'agent_output', 'agent_telemetry', 'topology', 'fault_state', 'fault_command',
    'fault_response', 'reference', 'diagnostics', 'physics_state', 'vehicle_state',
    'vehicle_command', 'vehicle_odometry',
)


def schema_dir() -> Path:
    """Return the directory holding the schema files (source tree or installed share)."""
    source = Path(__file__).resolve().parents[1] / 'msg_schemas'
    if (source / 'agent_output.yaml').is_file():
        return source
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('ft_formation')) / 'msg_schemas'


@lru_cache(maxsize=None)
def load_schema(name: str) -> dict:
    """Return the parsed schema ``name`` (e.g. ``'agent_output'``)."""
    if name not in SCHEMA_NAMES:
        raise KeyError(f'unknown schema {name!r}; known: {", ".join(SCHEMA_NAMES)}')
    with open(schema_dir() / f'{name}.yaml', encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def topic(name: str, agent_id: int | None = None) -> str:
    """Return the topic of schema ``name``, filled in for ``agent_id`` (1-based)."""
    pattern = load_schema(name)['topic']
    if '{id}' in pattern:
        if agent_id is None:
            raise ValueError(f'topic {pattern} needs an agent id')
        return pattern.format(id=int(agent_id))
    return pattern


def msg_type(name: str) -> str:
    """Return the message type of schema ``name``, e.g. ``'sensor_msgs/msg/JointState'``."""
    return load_schema(name)['type']


def drop_reasons(name: str) -> tuple[str, ...]:
    """Return the drop reasons (diagnostic counter names) that schema ``name`` declares."""
    return tuple(load_schema(name).get('validation') or {})


def labels(name: str, sizes: dict[str, int], neighbours: tuple[int, ...] = ()) -> list[str]:
    """
    Build the label list of a labelled-vector message.

    Parameters
    ----------
    name : str
        Schema name with a ``labels`` section.
    sizes : dict
        Size of each symbolic length used in the schema (``n``, ``q``, ``n_out``; a
        schema's ``sizes`` section documents the symbols that are not model dimensions),
        or a sequence of names: the group's labels are then ``'<group>.<name>'``.
    neighbours : tuple of int
        1-based ids of the in-neighbours in use (for ``used_stamp``).

    Returns
    -------
    list of str
        ``'<group>.<k>'`` labels in schema order; scalar groups are labelled by name.

    """
    out: list[str] = []
    schema = load_schema(name)
    for group, size in schema['labels'].items():
        if size == 'neighbours':
            out.extend(f'{group}.{j}' for j in neighbours)
        elif size == 1:
            out.append(group)
        else:
            if isinstance(size, str) and size not in sizes and size in schema.get('sizes', {}):
                count = ()     # a named size the caller has none of (e.g. no allocator values)
            else:
                count = sizes[size] if isinstance(size, str) else int(size)
            if isinstance(count, (list, tuple)):   # named entries, e.g. an allocator's
                out.extend(f'{group}.{name}' for name in count)
            else:
                out.extend(f'{group}.{k}' for k in range(count))
    return out
