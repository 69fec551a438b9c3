"""QoS profiles built from the ``qos`` sections of ``msg_schemas/``."""

from __future__ import annotations

from ft_formation import schemas
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}
_HISTORY = {'keep_last': HistoryPolicy.KEEP_LAST, 'keep_all': HistoryPolicy.KEEP_ALL}


def qos_for(name: str) -> QoSProfile:
    """Return the QoS profile that schema ``name`` states."""
    spec = schemas.load_schema(name)['qos']
    return QoSProfile(
        reliability=_RELIABILITY[spec['reliability']],
        durability=_DURABILITY[spec['durability']],
        history=_HISTORY[spec['history']],
        depth=int(spec['depth']))


def message_class(name: str):
    """Return the Python message class of schema ``name`` (e.g. JointState)."""
    package, _, msg = schemas.msg_type(name).split('/')
    module = __import__(f'{package}.msg', fromlist=[msg])
    return getattr(module, msg)
