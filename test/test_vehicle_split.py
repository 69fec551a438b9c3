"""
The vehicle apart from its controller, offline (issue 13, item 8).

* The two halves run as separate objects (an :class:`AgentCore` without a vehicle, a
  :class:`VehicleCore` with its own copy of the faults and its own physics inbox), wired
  as the ROS ``vehicles`` node and an agent node with ``-p vehicle:=topic`` are, give
  the offline engine's run bit for bit: on the default scenario (ESO, faults,
  measurement noise, plant error), on a scenario whose command has a part beside the
  faults (seed 000's tracker, ``fault_on_feedforward: false``) and on one with physical
  interaction (seed 004, Case 2).
* A rejoined agent (a restarted process) re-initialises its observer from its
  measurement and is back on the uninterrupted run's command within 2 s.
* The vehicle topics' readers are fuzzed: every message is either read (on the tick
  grid, finite, the right sizes) or dropped and counted by a schema reason.
"""

from pathlib import Path
import warnings

from ft_formation import schemas
from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate, switching_path, with_duration
from ft_formation.core.run_trace import trace_builder
from ft_formation.core.scenario import load_scenario
from ft_formation.core.vehicle_core import VehicleCore
from ft_formation.ros.vehicle_inputs import CommandReader, StateReader
import fuzz_messages as fm
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / 'ft_formation' / 'studies'
DEFAULT = REPO / 'params' / 'default.yaml'
TRACKER = STUDIES / 'yu2024' / 'scenarios' / 'example1.yaml'
COUPLED = STUDIES / 'liu2018' / 'scenarios' / 'case2_printed.yaml'
START = 1_765_000_000.0
SETTINGS = {'deadline': None, 'derandomize': True, 'max_examples': 300,
            'suppress_health_check': [HealthCheck.too_slow, HealthCheck.data_too_large]}
CASES = {'state': 0, 'command': 0, 'read': 0, 'dropped': 0}


def _load(path, duration):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return with_duration(load_scenario(path), duration)


def split_run(scenario, rejoin=None):
    """
    Run ``scenario`` with the two halves apart; return the telemetry per agent by tick.

    ``rejoin`` = ``(agent index, tick)``: that agent's controller is replaced at that
    tick by a new one that rejoins (its vehicle goes on under the last command).
    """
    n = scenario.n_agents
    agents = [AgentCore(scenario, i, own_vehicle=False) for i in range(n)]
    vehicles = [VehicleCore(scenario, i) for i in range(n)]
    path = switching_path(scenario)
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    rows = [[] for _ in range(n)]
    last = [None] * n
    for k in range(n_ticks):
        t = k * scenario.dt
        mode = path.mode_at(t)
        if scenario.interaction is not None:
            states = [v.x.copy() for v in vehicles]
            for v in vehicles:
                for j in v.physics.sources:
                    v.offer_state(j, t, states[j])
        if rejoin is not None and k == rejoin[1]:
            i = rejoin[0]
            agents[i] = AgentCore(scenario, i, own_vehicle=False)
            agents[i].rejoin(k)
        outputs = []
        for i, (agent, vehicle) in enumerate(zip(agents, vehicles)):
            if agent.mode != mode:
                agent.set_mode(mode)
            y, x = vehicle.output(), vehicle.x.copy()
            if rejoin is not None and i == rejoin[0] and rejoin[1] - 25 <= k < rejoin[1]:
                act = vehicle.actuate(*last[i])      # the controller is down: hold
                rows[i].append(None)
                continue
            d = agent.decide(y)
            last[i] = (d.u_cmd, d.bypass)
            act = vehicle.actuate(d.u_cmd, d.bypass)
            rows[i].append(agent.telemetry(d, x, act.u_cmd, act.u, act.xi))
            outputs.append((i, d))
        for sender, d in outputs:
            for receiver in agents:
                if receiver.index != sender:
                    receiver.receive(sender, d.t, d.tick, d.payload)
    return rows


def _trace(scenario, rows):
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    builder = trace_builder(scenario, n_ticks, list(range(1, scenario.n_agents + 1)))
    for i, agent_rows in enumerate(rows):
        for row in agent_rows:
            if row is not None:
                builder.add(i + 1, *row)
    return builder.build()


GROUPS = ('x', 'x_hat', 'h', 'r', 'u_cmd', 'u', 'f_true', 'f_hat', 'mode', 'coupling',
          'xi_phys')


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, g), getattr(b, g), equal_nan=True) for g in GROUPS) \
        and all(a.used_stamp[i].keys() == b.used_stamp[i].keys() and all(
            np.array_equal(a.used_stamp[i][j], b.used_stamp[i][j], equal_nan=True)
            for j in a.used_stamp[i]) for i in range(len(a.used_stamp)))


@pytest.mark.parametrize('path, duration, faulted', [
    (DEFAULT, 9.0, True), (TRACKER, 4.0, False), (COUPLED, 3.0, True)])
def test_the_halves_apart_are_the_engine_bit_for_bit(path, duration, faulted):
    """Agent and vehicle as separate objects give the offline engine's run exactly."""
    scenario = _load(path, duration)
    split = _trace(scenario, split_run(scenario))
    engine = simulate(scenario)
    assert np.isfinite(split.x).all()
    assert (np.abs(split.u - split.u_cmd).max() > 0.01) == faulted   # the faults acted
    assert _same(split, engine)


def test_the_split_check_fails_when_the_halves_disagree():
    """The comparison can fail: a vehicle given another command differs from the engine."""
    scenario = _load(DEFAULT, 2.0)
    engine = simulate(scenario)
    rows = split_run(scenario, rejoin=(2, 50))
    assert not _same(_trace(scenario, rows), engine)


def test_a_rejoined_agent_is_back_on_the_uninterrupted_command_within_2_s():
    """
    Agent 3's controller is down 0.5 s, then a new one rejoins from the measurement.

    Its observer starts at the least-squares state of ``y``; within 2 s its command is
    back within 5 % (of the command's own RMS) of the uninterrupted run's. Failing case:
    a rejoin that kept the initial-state observer (x_hat(0)) is still off after 2 s.
    """
    scenario = _load(DEFAULT, 14.0)
    dt = scenario.dt
    base = split_run(scenario)
    k0 = int(round(8.0 / dt))
    rows = split_run(scenario, rejoin=(2, k0))
    n, q = 4, 2
    cmd = slice(2 + 4 * n, 2 + 4 * n + q)
    ref = np.array([r[1][cmd] for r in base[2]])
    got = np.array([np.full(q, np.nan) if r is None else r[1][cmd] for r in rows[2]])
    scale = np.sqrt(np.mean(ref ** 2))
    err = np.abs(got - ref).max(axis=1) / scale
    after = slice(k0 + int(round(2.0 / dt)), None)
    assert np.nanmax(err[after]) < 0.05, np.nanmax(err[after])
    assert np.nanmax(err[k0:k0 + 5]) > np.nanmax(err[after])     # it was off at first
    # The observer started from the measurement: the rejoined estimate is y's state.
    x_hat0 = rows[2][k0][1][2 + n:2 + 2 * n]
    x_true0 = rows[2][k0][1][2:2 + n]
    assert np.abs(x_hat0 - x_true0).max() < 0.05


def _late_commands(scenario, late: int, every: int, report: bool) -> np.ndarray:
    """
    Run with agent ``late``'s command late on every ``every``-th tick (its vehicle holds).

    ``report``: the agent's observer is told the command the vehicle used (what the
    vehicles node reports); otherwise it assumes its own. Returns its ``f_hat`` (K, q).
    """
    n = scenario.n_agents
    agents = [AgentCore(scenario, i, own_vehicle=False) for i in range(n)]
    vehicles = [VehicleCore(scenario, i) for i in range(n)]
    path = switching_path(scenario)
    used = [np.zeros(v.q) for v in vehicles]
    f_hat = []
    for k in range(int(round(scenario.duration / scenario.dt)) + 1):
        mode = path.mode_at(k * scenario.dt)
        outputs = []
        for i, (agent, vehicle) in enumerate(zip(agents, vehicles)):
            if agent.mode != mode:
                agent.set_mode(mode)
            d = agent.decide(vehicle.output(), used[i] if (report and k) else None)
            if i == late and k % every == 0 and k:
                act = vehicle.actuate(used[i], None)          # late: held the last one
            else:
                act = vehicle.actuate(d.u_cmd, d.bypass)
            used[i] = act.u_cmd
            outputs.append((i, d))
            if i == late:
                f_hat.append(d.f_hat.copy())
        for sender, d in outputs:
            for receiver in agents:
                if receiver.index != sender:
                    receiver.receive(sender, d.t, d.tick, d.payload)
    return np.array(f_hat)


LATE_AGENT = 1      # 0-based: agent 2


def test_a_held_command_is_not_read_as_a_fault_when_the_vehicle_reports_it():
    """
    Agent 2's command is late on every 5th tick, so its vehicle holds the previous one.

    Told the command the vehicle used (the vehicles node's report), the observer's fault
    estimate stays what it is without holds (measured: within 0.009); assuming its own
    command, it reads the holds as an actuator fault (0.22 off). Failing case:
    ``report=False``.
    """
    scenario = _load(DEFAULT, 7.0)
    nominal = _late_commands(scenario, LATE_AGENT, 10**9, True)[50:]
    told = np.abs(_late_commands(scenario, LATE_AGENT, 5, True)[50:] - nominal).max()
    guessed = np.abs(_late_commands(scenario, LATE_AGENT, 5, False)[50:] - nominal).max()
    assert told < 0.02 and guessed > 0.1, (told, guessed)


def _grid_stamp(msg, draw, dt):
    """Put about half of the messages on the tick grid (the readers' good case)."""
    if draw(st.booleans()):
        fm.seconds_to_stamp(START + draw(st.integers(0, 400)) * dt, msg.header.stamp)
    return msg


@st.composite
def vehicle_messages(draw, names, dt):
    msg = draw(fm.joint_states(['agent_2'], names, START + 4.0))
    return _grid_stamp(msg, draw, dt)


def _check(result, drops, before, sizes):
    assert (result is None) == (sum(drops.values()) == before + 1)
    if result is None:
        CASES['dropped'] += 1
        return
    CASES['read'] += 1
    k, *vectors = result
    assert isinstance(k, int) and k >= 0
    for v, size in zip(vectors, sizes):
        if v is not None:
            assert v.shape == (size,) and np.all(np.isfinite(v))


DROPS = {}


def _drop(reason, detail=''):
    assert reason in schemas.drop_reasons('vehicle_state') + \
        schemas.drop_reasons('vehicle_command'), reason
    assert isinstance(detail, str)
    DROPS[reason] = DROPS.get(reason, 0) + 1


STATE = StateReader(2, 4, 4, 2, 0.02, _drop)
COMMAND = CommandReader(2, 2, 0.02, _drop)


@settings(**SETTINGS)
@given(st.one_of(vehicle_messages(STATE.layouts['simulated'], 0.02),
                 vehicle_messages(STATE.layouts['measurement'], 0.02)))
def test_fuzz_the_vehicle_state_reader(msg):
    """Every measurement message is read or dropped once, by a schema reason."""
    CASES['state'] += 1
    before = sum(DROPS.values())
    result = STATE.read(msg, START)
    _check(result, DROPS, before, (4,))
    if result is not None and result[2] is not None:
        truth = result[2]
        assert truth.x.shape == (4,) and truth.u.shape == (2,) and truth.xi.shape == (4,)


@settings(**SETTINGS)
@given(st.one_of(vehicle_messages(COMMAND.layouts['bypass'], 0.02),
                 vehicle_messages(COMMAND.layouts['u'], 0.02)))
def test_fuzz_the_vehicle_command_reader(msg):
    """Every command message is read or dropped once, by a schema reason."""
    CASES['command'] += 1
    before = sum(DROPS.values())
    _check(COMMAND.read(msg, START, 4.0), DROPS, before, (2, 2))


def test_the_vehicle_fuzzers_ran_their_cases():
    """Report and check the number of cases (runs after the fuzzers of this file)."""
    print(f'vehicle input fuzzers: {CASES}, drops {DROPS}')
    assert CASES['state'] >= 300 and CASES['command'] >= 300
    assert CASES['read'] >= 100 and CASES['dropped'] >= 200
