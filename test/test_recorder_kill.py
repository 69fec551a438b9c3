"""
Integration: kill -9 of the recorder mid-run, then ``ft-formation reindex`` (issue 13, item 9).

Real processes on a domain of this session (``ros_env``, localhost discovery): the
topology manager, two agents at 50 Hz and the recorder. The test process listens to what
the agents publish on ``/agent_<i>/telemetry`` and ``/agent_<i>/output`` (the header
stamp of each message is its tick, ``start_time + k dt``), kills the recorder's process
group with SIGKILL at a random moment (seeded; the seed is printed, and
``FT_FORMATION_KILL_SEED`` repeats a run), rebuilds the bag with ``ft-formation
reindex``, opens it with rosbags and compares, topic by topic:

* not more than was sent: every recovered message is on the agent's tick grid (the
  listener may miss one: DDS matches it with each agent on its own), once, stamped and
  received before the kill;
* not fewer than sent minus the last second: from the recorder's first message of a
  topic on, every message the listener had received 1 s before the kill is in the bag,
  an unbroken run of ticks; and that first message is at most ``MATCH_BOUND`` after the
  first one sent.
"""

import os
from pathlib import Path
import random
import signal
import subprocess
import time

from ft_formation.launch_util import ProcessGroup, resolve_executable
import pytest
from ros_probe import ProbeNode, two_agents

RATE = 50
SCENARIO = two_agents('kill_test', 20, RATE)
#: What a kill may lose: the last second before it (the recorder flushes every 0.25 s).
BOUND = 1.0
#: How much later than the test's listener the recorder may start hearing a topic: DDS
#: matches each publisher with each subscriber on its own (0.68 s later seen in CI).
MATCH_BOUND = 2.0
TOPICS = [f'/agent_{i}/{kind}' for i in (1, 2) for kind in ('telemetry', 'output')]

pytestmark = [pytest.mark.ros, pytest.mark.slow]


class Listener(ProbeNode):
    """A node of the test process that notes every agent message: stamp, arrival time."""

    def __init__(self, env):
        """Join the session's domain (localhost only) and subscribe to TOPICS."""
        from ft_formation.ros.qos import message_class, qos_for
        super().__init__(env, 'kill_test_listener')
        self.got = {topic: [] for topic in TOPICS}
        for topic in TOPICS:
            name = 'agent_' + topic.rsplit('/', 1)[1]
            self.node.create_subscription(
                message_class(name), topic,
                lambda msg, topic=topic: self.got[topic].append(
                    ((msg.header.stamp.sec, msg.header.stamp.nanosec), time.time())),
                qos_for(name))

    def recorder_listens(self) -> bool:
        """Return True once a second subscriber (the recorder) is on every topic."""
        return all(self.node.count_subscribers(t) >= 2 for t in TOPICS)


def _recovered(bag: Path) -> tuple[dict, dict]:
    """Return ``{topic: [(stamp, receive ns)]}`` of the bag and its metadata counts."""
    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    out = {topic: [] for topic in TOPICS}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, stamp, raw in reader.messages(connections=conns):
            header = reader.deserialize(raw, conn.msgtype).header
            out[conn.topic].append(((header.stamp.sec, header.stamp.nanosec), stamp))
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    return out, counts


def _seconds(stamp) -> float:
    return stamp[0] + stamp[1] * 1e-9


def test_kill_9_loses_at_most_the_last_second(ros_env, tmp_path):
    seed = int(os.environ.get('FT_FORMATION_KILL_SEED', time.time_ns() % 2**31))
    rng = random.Random(seed)
    delay = rng.uniform(1.0, 6.0)
    print(f'kill test: seed {seed} (FT_FORMATION_KILL_SEED={seed} repeats it): SIGKILL '
          f'{delay:.3f} s after the first tick')
    scenario = tmp_path / 'kill_test.yaml'
    scenario.write_text(SCENARIO, encoding='utf-8')
    out = tmp_path / 'out'
    listener = Listener(ros_env)
    try:
        with ProcessGroup() as group:
            args = ['--ros-args', '-p', f'scenario:={scenario}']
            recorder = group.start(resolve_executable('recorder') + args +
                                   ['-p', f'out_dir:={out}'], env=ros_env,
                                   log_path=tmp_path / 'recorder.log')
            for agent in (1, 2):
                group.start(resolve_executable('agent') + args + ['-p', f'agent_id:={agent}'],
                            env=ros_env, log_path=tmp_path / f'agent_{agent}.log')
            assert listener.spin(30, listener.recorder_listens), 'the recorder did not start'
            group.start(resolve_executable('topology_manager') + args +
                        ['-p', 'start_delay:=1.0'], env=ros_env,
                        log_path=tmp_path / 'topology_manager.log')
            assert listener.spin(30, lambda: all(listener.got.values())), 'no agent ticks'
            listener.spin(delay)
            assert recorder.poll() is None, (tmp_path / 'recorder.log').read_text()
            before = time.time()
            os.killpg(recorder.pid, signal.SIGKILL)
            recorder.wait(timeout=10)
            after = time.time()
            listener.spin(0.5)                     # what was on the way when it died
    finally:
        listener.close()
    assert recorder.returncode == -signal.SIGKILL
    bag = out / 'bag'
    assert not (bag / 'metadata.yaml').exists() and (bag / 'bag.mcap').is_file()
    proc = subprocess.run(resolve_executable('ft-formation') + ['reindex', str(bag)],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    print(proc.stdout.splitlines()[0])
    recovered, counts = _recovered(bag)
    for topic in TOPICS:
        sent = [stamp for stamp, _ in listener.got[topic]]
        got = recovered[topic]
        stamps = [stamp for stamp, _ in got]
        assert stamps, f'{topic}: nothing recovered'
        # The stream's ticks, from the first message either heard: the listener too
        # may miss a message (DDS matches it with each agent on its own), so what was sent
        # is the agent's tick grid, not what the listener heard.
        origin = min(_seconds(sent[0]), _seconds(stamps[0]))
        ticks = [(_seconds(s) - origin) * RATE for s in stamps]
        k = [round(x) for x in ticks]
        assert all(abs(x - i) < 1e-3 for x, i in zip(ticks, k)), f'{topic}: off the tick grid'
        # Not a loss at the kill: what was sent before the recorder heard the topic.
        assert 0 <= k[0] <= MATCH_BOUND * RATE, (
            f'{topic}: the bag starts {k[0] / RATE:.2f} s after the first message sent')
        due = [stamp for stamp, arrived in listener.got[topic]
               if arrived <= before - BOUND and _seconds(stamp) >= _seconds(stamps[0])]
        lost = [_seconds(s) for s in sent if _seconds(stamps[-1]) < _seconds(s) < before]
        print(f'  {topic}: sent before the kill {sum(_seconds(s) < after for s in sent)}, '
              f'recovered {len(stamps)} from {k[0] / RATE:.2f} s on, due (sent > {BOUND:g} s '
              f'before) {len(due)}; lost the last {before - min(lost, default=before):.3f} s')
        assert counts[topic] == len(got), topic
        # not more than sent: each once, on the tick grid, stamped and recorded before the
        # kill, an unbroken run
        assert len(set(stamps)) == len(stamps), f'{topic}: a message recorded twice'
        assert k == list(range(k[0], k[0] + len(k))), f'{topic}: a gap in the bag'
        assert all(_seconds(s) < after for s in stamps), f'{topic}: stamped after the kill'
        assert all(ns * 1e-9 < after for _, ns in got), f'{topic}: received after the kill'
        # not fewer than sent minus the last second
        missing = set(due) - set(stamps)
        assert not missing, (f'{topic}: {len(missing)} messages sent more than {BOUND:g} s '
                             f'before the kill are missing (seed {seed})')
