"""
Hypothesis strategies of ROS messages with hostile content (issue 13, item 10).

Shared by the offline input fuzzers (``test_fuzz_inputs.py``) and the ROS burst test
(``test_fuzz_agent_ros.py``). The messages are the real ROS Python message classes
(``sensor_msgs/JointState``, ``std_msgs/String``, ``diagnostic_msgs/DiagnosticArray``),
which check their field types as rclpy's deserialisation does; the contents are what a
faulty or hostile publisher can put in them: NaN, inf, 1e308, wrong lengths and
labels, other senders, negative, huge or unnormalised stamps, unicode, JSON of the wrong
shape, numbers JSON turns into inf, nesting too deep to parse.
"""

import json
import math

from hypothesis import strategies as st

INT32 = st.integers(-2**31, 2**31 - 1)
UINT32 = st.integers(0, 2**32 - 1)
FLOATS = st.one_of(
    st.floats(-10.0, 10.0), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, math.nan, math.inf, -math.inf]))
TEXT = st.text(max_size=16)
#: JSON texts that break parsers: deep nesting, numbers that become inf, odd tokens.
JSON_JUNK = st.sampled_from([
    '', ' ', 'null', 'true', '1', '1e400', '-1e400', 'NaN', 'Infinity', '"x"', '[]', '{}',
    '[' * 5000 + ']' * 5000, '{"a":' * 3000 + '1' + '}' * 3000, '1' * 5000, '{"', '\x00',
    '{"start_time": 1e400, "mode": 1}', '{"start_time": NaN, "mode": 1}',
    '{"start_time": 1, "mode": 1e400}', '{"start_time": 1, "mode": -1e400}',
    '{"agent": 1e400, "faults": []}', '{"agent": NaN, "faults": []}',
    '{"agent": 1, "revision": 1e400, "faults": []}', '{"agent": 1, "faults": {"a": 1}}',
    '{"agent": 1, "faults": "loe"}', '{"agent": 1, "faults": [1, 2]}',
    '{"agent": 1, "faults": [[1]]}'])
#: Any JSON value (for a field of an object that is otherwise right).
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70),
              st.floats(allow_nan=True, allow_infinity=True), TEXT),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(TEXT, inner, max_size=3)),
    max_leaves=6)


def seconds_to_stamp(seconds: float, stamp) -> None:
    """Fill a builtin_interfaces/Time with ``seconds`` (int32 seconds, 0 <= nanosec < 1e9)."""
    sec = int(seconds // 1)
    stamp.sec = max(min(sec, 2**31 - 1), -2**31)
    stamp.nanosec = min(int((seconds - sec) * 1e9), 999_999_999)


@st.composite
def joint_states(draw, frames, names, now: float):
    """
    Return a JointState for a topic whose good frame ids and labels are given.

    About a third are valid (one of ``frames``, ``names``, finite values, a stamp in
    the last 3 s before ``now``, a wall-clock time); the rest break one or more fields.
    """
    from sensor_msgs.msg import JointState
    msg = JointState()
    valid = draw(st.integers(0, 2)) == 0
    msg.header.frame_id = draw(st.sampled_from(frames)) if valid or draw(st.booleans()) \
        else draw(st.one_of(TEXT, st.sampled_from(['agent_0', 'agent_-1', 'agent_02',
                                                   'agent_99999999999999999999', 'AGENT_1',
                                                   ' agent_1', 'agent_1\x00'])))
    if valid or draw(st.booleans()):
        labels = list(names)
    else:
        labels = draw(st.one_of(
            st.lists(TEXT, max_size=8), st.permutations(names).map(list),
            st.just(list(names)[:-1]), st.just(list(names) + ['x.9']),
            st.just([n.upper() for n in names])))
    msg.name = labels
    size = len(names) if valid or draw(st.booleans()) else draw(st.integers(0, 12))
    values = st.floats(-10.0, 10.0) if valid else FLOATS
    msg.position = draw(st.lists(values, min_size=size, max_size=size))
    if draw(st.booleans()):
        msg.velocity = draw(st.lists(FLOATS, max_size=4))
    if valid or draw(st.booleans()):
        seconds_to_stamp(now - draw(st.floats(0.0, 3.0)), msg.header.stamp)
    else:
        msg.header.stamp.sec = draw(st.one_of(INT32, st.sampled_from([0, -1, 2**31 - 1])))
        msg.header.stamp.nanosec = draw(UINT32)
    return msg


def json_objects(fields: dict):
    """Return JSON texts of objects with ``fields`` (strategies), some fields broken."""
    @st.composite
    def build(draw):
        data = {}
        for key, good in fields.items():
            choice = draw(st.integers(0, 5))
            if choice == 0:
                continue                                  # the field left out
            data[key] = draw(JSON_VALUES) if choice == 1 else draw(good)
        return json.dumps(data)
    return st.one_of(build(), build(), JSON_JUNK, TEXT)


def strings(texts):
    """Return std_msgs/String messages carrying the texts of ``texts``."""
    from std_msgs.msg import String
    return texts.map(lambda text: String(data=text))


def fault_specs(agent: int, q: int):
    """Return fault spec objects for ``/agent_<i>/fault_state``, valid or near it."""
    good = st.fixed_dictionaries({
        'agent': st.just(agent), 'channel': st.integers(1, q),
        'type': st.sampled_from(['loe', 'bias', 'lock', 'float']),
        'value': st.one_of(st.floats(0.0, 1.0), st.just('0.5 + 0.1*sin(t)')),
        'start': st.floats(0.0, 5.0), 'end': st.none()})

    def spoil(spec, key, value):
        out = dict(spec)
        out[key] = value
        return out
    keys = st.sampled_from(['agent', 'channel', 'type', 'value', 'start', 'end', 'seed', ''])
    return st.one_of(good, st.builds(spoil, good, keys, JSON_VALUES),
                     st.builds(spoil, good, keys, st.sampled_from(
                         ['1/(t-1)', 'log(t-5)', '(' * 300 + 't' + ')' * 300, 'x' * 3000,
                          math.inf, math.nan, 1e308, -1, 0, True]))).map(
        lambda spec: {k: v for k, v in spec.items() if v is not None or k == 'end'})


def fault_states(agent: int, q: int):
    """Return std_msgs/String fault state messages for agent ``agent``."""
    return strings(json_objects({
        'sender': st.just('fault_injector'),
        'agent': st.one_of(st.just(agent), st.integers(-3, 9)),
        'revision': st.integers(0, 10**6),
        'faults': st.lists(fault_specs(agent, q), max_size=4)}))


def topologies(start_time: float, n_modes: int, spread: float = 5.0):
    """Return topology messages of a run started at ``start_time`` (give or take spread)."""
    return strings(json_objects({
        'sender': st.just('topology_manager'),
        'start_time': st.one_of(st.just(start_time), st.floats(start_time - spread,
                                                               start_time + spread)),
        'mode': st.integers(0, n_modes + 1),
        'since': st.floats(-1.0, 30.0),
        'previous_mode': st.integers(0, n_modes + 1),
        'switch_index': st.integers(0, 5)}))


def diagnostic_arrays():
    """Return DiagnosticArray messages with agent-like statuses and odd values."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    keys = st.one_of(TEXT, st.sampled_from([
        'timing.ticks', 'timing.late', 'timing.worst_lateness_s', 'timing.burst_max',
        'timing.calls',
        'link.1.sent', 'link.2.delivered', 'link.1.delay_mean', 'link.99999999999999.sent',
        'link.1.', 'dropped.stale', 'physics.1.late']))
    values = st.one_of(TEXT, st.sampled_from(['1', '0', '-1', 'nan', 'inf', '-inf', '1e400',
                                              '9' * 5000, '', 'None', '0x10', '1_0']))
    status = st.builds(
        DiagnosticStatus,
        level=st.integers(0, 255).map(lambda v: bytes([v])),
        name=TEXT, message=TEXT,
        hardware_id=st.one_of(TEXT, st.sampled_from([
            'agent_1', 'agent_2', 'agent_0', 'agent_x', 'agent_', 'agent_1_2',
            'agent_' + '9' * 5000, 'recorder'])),
        values=st.lists(st.builds(KeyValue, key=keys, value=values), max_size=6))
    return st.builds(DiagnosticArray, status=st.lists(status, max_size=3))
