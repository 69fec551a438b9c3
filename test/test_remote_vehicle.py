"""
The agent's side of a vehicle apart (``ros/remote_vehicle.py``), without a ROS graph.

A stand-in node records what the agent publishes; measurements are ``y``-only vehicle
states (a real vehicle's driver). Checked: a tick runs when its measurement is in and
its command goes out; an agent that fell behind runs every tick of its backlog in order
but sends only the commands its vehicle can still use (a measurement of the next tick
already in means the vehicle has stepped this one: ``vehicle.stale``).
Failing case: sending every command of the backlog gives five commands, not one.
"""

from pathlib import Path
from types import SimpleNamespace

from ft_formation.core.agent import AgentCore
from ft_formation.core.scenario import load_scenario
from ft_formation.ros.common import seconds_to_stamp
from ft_formation.ros.qos import message_class
from ft_formation.ros.remote_vehicle import RemoteVehicle
import numpy as np
import pytest

pytestmark = pytest.mark.filterwarnings('ignore::UserWarning')

START = 1000.0          # the run's start time (s since the epoch), any value
DEFAULT = Path(__file__).resolve().parents[1] / 'params' / 'default.yaml'


class _Publisher:
    def __init__(self, sent):
        self.sent = sent

    def publish(self, msg):
        self.sent.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - START,
                          list(msg.position)))


class _Node:
    """What RemoteVehicle uses of the agent node: its core, clock and publishers."""

    def __init__(self, core):
        self.core, self.agent_id = core, 1
        self.now = -1.0                       # scenario time; before the start
        self.clock = SimpleNamespace(start_time=START, t=lambda: self.now)
        self.commands, self.outputs, self.telemetry, self.dropped = [], [], [], []
        self.diagnostics = SimpleNamespace(drop=lambda r, d='': self.dropped.append(r))
        self.timing = SimpleNamespace(tick=lambda late, burst: None)
        self.inputs = SimpleNamespace(mode_at=lambda t: core.mode)
        self._n_ticks = 1000

    def create_publisher(self, msg_type, topic, qos):
        return _Publisher(self.commands)

    def create_subscription(self, *args):
        return None

    def get_logger(self):
        return SimpleNamespace(info=lambda text: None)

    def publish_output(self, t, payload):
        self.outputs.append(t)

    def publish_telemetry(self, tick, t, names, values):
        self.telemetry.append(tick)


@pytest.fixture
def agent():
    scenario = load_scenario(DEFAULT)
    core = AgentCore(scenario, 0, own_vehicle=False)
    node = _Node(core)
    return node, RemoteVehicle(node), scenario


def _state(scenario, k: int, y) -> object:
    msg = message_class('vehicle_state')()
    msg.header.frame_id = 'agent_1'
    seconds_to_stamp(START + k * scenario.dt, msg.header.stamp)
    msg.name = [f'y.{i}' for i in range(len(y))]
    msg.position = [float(v) for v in y]
    return msg


def test_a_tick_runs_when_its_measurement_is_in_and_sends_its_command(agent):
    node, vehicle, scenario = agent
    y = np.zeros(vehicle.core.kind.model.p)
    node.now = 0.0
    vehicle.on_state(_state(scenario, 0, y))
    node.now = scenario.dt
    vehicle.on_state(_state(scenario, 1, y))
    assert [round(t / scenario.dt) for t, _ in node.commands] == [0, 1]
    assert node.outputs == [0.0, scenario.dt] and vehicle.counts['stale'] == 0
    assert node.telemetry == [0] and node.dropped == []   # tick 0 closed by y_1


def test_a_backlog_runs_in_order_and_sends_only_the_usable_command(agent):
    node, vehicle, scenario = agent
    y = np.zeros(vehicle.core.kind.model.p)
    for k in range(5):                       # arrive before the agent could run them
        vehicle.on_state(_state(scenario, k, y))
    assert node.commands == [] and vehicle.core.tick == 0
    node.now = 4 * scenario.dt
    vehicle.run_ticks(node.now)
    assert vehicle.core.tick == 5 and len(node.outputs) == 5      # every tick ran
    assert [round(t / scenario.dt) for t, _ in node.commands] == [4]
    assert vehicle.counts['stale'] == 4 and vehicle.counts['rejoins'] == 0
