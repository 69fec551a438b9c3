"""
A neighbour sample of a tick the receiver has not run yet waits until it has (core/agent.py).

Over ROS a neighbour's tick-k sample often arrives before the receiver's own tick-k timer
call (13 % of the uses in a ten-agent li2025 run); used at once it made the run depend on
which agent ran first, and the ROS states drifted from the offline engine's (a max gap of
7-17 on states of 100). Checks with their failing cases:

* any order of steps and deliveries within a tick (hypothesis) gives the engine's states
  bit for bit; with the hold switched off (``EARLY_HOLD_LIMIT = 0``) the same orders do
  not;
* a sample from a tick already run is offered at once (no hold: the engine's order is
  unchanged);
* a stalled agent holds at most ``EARLY_HOLD_LIMIT`` samples.
"""

from pathlib import Path

from ft_formation.core import agent as agent_module
from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate, switching_path, with_duration
from ft_formation.core.scenario import load_scenario
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / 'params/default.yaml'          # ESO agents, delays, loss, switching
TICKS = 60


def _interleaved(scenario, seed: int, early_share: float) -> np.ndarray:
    """Run like the engine, but each tick in a random order of steps and deliveries."""
    rng = np.random.default_rng(seed)
    agents = [AgentCore(scenario, i) for i in range(scenario.n_agents)]
    path = switching_path(scenario)
    states = []
    for k in range(TICKS):
        mode = path.mode_at(k * scenario.dt)
        later = []
        for i in rng.permutation(len(agents)):
            a = agents[i]
            if a.mode != mode:
                a.set_mode(mode)
            result = a.step()
            for receiver in agents:
                if receiver.index == a.index:
                    continue
                delivery = (receiver, a.index, result)
                # delivered at once: some receivers have not run tick k yet
                if rng.random() < early_share:
                    receiver.receive(a.index, result.t, result.tick, result.output)
                else:
                    later.append(delivery)
        for receiver, sender, result in later:
            receiver.receive(sender, result.t, result.tick, result.output)
        states.append([a.plant.x.copy() for a in agents])
    return np.array(states)


@pytest.fixture(scope='module')
def scenario_and_engine():
    scenario = with_duration(load_scenario(DEFAULT), TICKS * load_scenario(DEFAULT).dt)
    trace = simulate(scenario)
    engine = np.transpose(np.asarray(trace.x), (1, 0, 2))[1:TICKS + 1]
    return scenario, engine


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), share=st.floats(0.2, 1.0))
def test_any_order_within_a_tick_is_the_engine(scenario_and_engine, seed, share):
    scenario, engine = scenario_and_engine
    ours = _interleaved(scenario, seed, share)
    assert ours.shape == engine.shape
    assert np.array_equal(ours, engine)


def test_without_the_hold_the_order_changes_the_run(scenario_and_engine, monkeypatch):
    scenario, engine = scenario_and_engine
    monkeypatch.setattr(agent_module, 'EARLY_HOLD_LIMIT', 0)
    ours = _interleaved(scenario, 7, 0.8)
    assert np.abs(ours - engine).max() > 1e-6


def test_samples_of_ticks_already_run_are_offered_at_once():
    scenario = load_scenario(DEFAULT)
    a = AgentCore(scenario, 0)
    j = next(iter(a.links))
    a.step()                                   # tick 0 run; the next is 1
    payload = np.zeros(a.sender_payload_size(j))
    assert a.receive(j, 0.0, 0, payload)
    assert a.links[j].stats.sent == 1 and not a._early
    assert a.receive(j, scenario.dt, 1, payload)     # tick 1 not run: held
    assert a.links[j].stats.sent == 1 and len(a._early) == 1
    a.step()
    assert a.links[j].stats.sent == 2 and not a._early


def test_a_stalled_agent_holds_at_most_the_limit(monkeypatch):
    monkeypatch.setattr(agent_module, 'EARLY_HOLD_LIMIT', 5)
    scenario = load_scenario(DEFAULT)
    a = AgentCore(scenario, 0)
    j = next(iter(a.links))
    payload = np.zeros(a.sender_payload_size(j))
    for k in range(1, 12):
        a.receive(j, k * scenario.dt, k, payload)
    assert len(a._early) == 5 and a.links[j].stats.sent == 6
