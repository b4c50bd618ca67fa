"""sim_node through real reset/step services in an in-process executor."""

import math

from geometry_msgs.msg import WrenchStamped
from graph_harness import Spinning
from lifespan_interfaces.msg import LoadSamples
from lifespan_interfaces.srv import ResetEpisode, StepEpisode
from lifespan_sim.scripted import DOOR_STRATEGIES
from lifespan_sim.sim_node import SimNode
from lifespan_tools.messages import get_history, history_from_msgs
import numpy as np
from project_paths import INSTALL
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState


@pytest.fixture(params=['object_moving'])
def graph(request, ros_context):
    task = request.param
    g = Spinning(ros_context, SimNode(context=ros_context, parameter_overrides=[
        Parameter('tool', value='tool2'), Parameter('task', value=task)]))
    seen = {'wrench': g.subscribe(WrenchStamped, '/sim_node/wrench'),
            'loads': g.subscribe(LoadSamples, '/sim_node/tool_loads'),
            'door': g.subscribe(JointState, '/sim_node/door_state')}
    yield g.call, g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step'), seen
    g.close()


def test_bad_requests_then_an_episode(graph):
    call, reset, step, seen = graph
    r = call(step, StepEpisode.Request(action=[1.0, 0.0]))
    assert not r.success and 'reset' in r.message
    r = call(reset, ResetEpisode.Request(seed=3))
    assert r.success and len(r.observation) == 4
    for bad in ([1.0], [1.0, 0.0, 0.0], [math.nan, 0.0], [0.0, math.inf]):
        r = call(step, StepEpisode.Request(action=bad))
        assert not r.success and r.message
    contacts = 0
    for _ in range(20):
        r = call(step, StepEpisode.Request(action=[1.0, 0.0]))
        assert r.success, r.message
        contacts += sum(len(s.loads) for s in r.loads)
        if r.terminated or r.truncated:
            break
    assert r.terminated or r.truncated
    assert contacts > 0 and len(r.loads) == 60
    r = call(step, StepEpisode.Request(action=[0.0, 0.0]))
    assert not r.success and 'reset' in r.message
    assert seen['wrench'] and seen['wrench'][-1].header.frame_id == 'flange'
    assert seen['loads'] and len(seen['loads'][-1].samples) == 60


def test_same_seed_same_episode(graph):
    call, reset, step, _ = graph
    runs = []
    for _ in range(2):
        obs = [list(call(reset, ResetEpisode.Request(seed=11)).observation)]
        for _ in range(3):
            obs.append(list(call(step, StepEpisode.Request(action=[0.8, 0.2])).observation))
        runs.append(obs)
    assert runs[0] == runs[1]
    a = call(reset, ResetEpisode.Request(seed=-1)).observation
    b = call(reset, ResetEpisode.Request(seed=-1)).observation
    assert list(a) != list(b)      # a negative seed continues the node's own stream


@pytest.mark.parametrize('graph', ['door_opening'], indirect=True)
def test_door_opening_through_the_services(graph):
    call, reset, step, seen = graph
    r = call(reset, ResetEpisode.Request(seed=0))
    assert r.success and len(r.observation) == 5
    r = call(step, StepEpisode.Request(action=[0.0, 1.0]))
    assert not r.success and '3 values' in r.message
    for action in DOOR_STRATEGIES['press, pull and lift']:
        r = call(step, StepEpisode.Request(action=[float(a) for a in action]))
        assert r.success, r.message
        if r.terminated or r.truncated:
            break
    assert r.terminated and r.task_success and r.task_reward >= 1.0
    assert len(r.loads) == 120 and any(s.loads for s in r.loads)
    door = seen['door'][-1]
    assert door.name == ['door_hinge', 'door_handle']
    assert door.position[0] == pytest.approx(r.observation[4], abs=1e-6)


def test_unknown_task_and_gui_without_display_stop_the_node(ros_context, monkeypatch):
    monkeypatch.delenv('DISPLAY', raising=False)
    with pytest.raises(ValueError, match='display'):
        SimNode(context=ros_context, parameter_overrides=[Parameter('gui', value=True)])
    with pytest.raises(ValueError, match='task must be one of'):
        SimNode(context=ros_context, parameter_overrides=[Parameter('task', value='juggle')])


def test_an_unusable_tool_is_answered_and_can_be_replaced(ros_context):
    """Tool4 on the door, or an unknown tool: success=false, the node keeps serving."""
    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter('task', value='door_opening'), Parameter('tool', value='tool4')])
    try:
        ok, message, _ = node.sim.reset(0)
        assert not ok and 'tool4' in message and 'gap' in message
        result = node.set_parameters([Parameter('tool', value='no_such_tool')])[0]
        assert not result.successful and 'no_such_tool' in result.reason
        result = node.set_parameters([Parameter('seed', value=5)])[0]
        assert not result.successful
        assert node.set_parameters([Parameter('tool', value='tool2')])[0].successful
        ok, message, obs = node.sim.reset(0)
        assert ok and len(obs) == 5 and node.env.config.tool == 'tool2'
    finally:
        node.destroy_node()


@pytest.mark.parametrize('task,period', [('object_moving', 0.25), ('door_opening', 0.5)])
def test_the_shipped_params_file_keeps_each_task_s_control_period(ros_context, task, period):
    """config/sim_node.yaml serves both tasks: its control period is the task's own."""
    params = INSTALL / 'lifespan_sim' / 'share' / 'lifespan_sim' / 'config' / 'sim_node.yaml'
    node = SimNode(context=ros_context, cli_args=[
        '--ros-args', '--params-file', str(params), '-p', 'task:=%s' % task])
    try:
        assert node.task == task and node.env.config.control_period_s == period
    finally:
        node.destroy_node()


def test_flat_loads_reply_carries_the_same_loads_as_the_nested_one(graph):
    call, reset, step, seen = graph
    replies = {}
    for flat in (False, True):
        call(reset, ResetEpisode.Request(seed=5))
        replies[flat] = [call(step, StepEpisode.Request(action=[1.0, 0.0], flat_loads=flat))
                         for _ in range(3)]
    for nested, flat in zip(replies[False], replies[True]):
        assert nested.success and flat.success, (nested.message, flat.message)
        assert len(flat.loads) == 0 and len(flat.loads_time) == 60
        a = history_from_msgs(nested.loads, min_samples=0)
        b = get_history(flat, 'loads', min_samples=0)
        for field in ('time', 'sample', 'point', 'force'):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert sum(len(s.loads) for r in replies[False] for s in r.loads) > 0
    # the topic still carries LoadSample[] for a listener
    assert seen['loads'] and len(seen['loads'][-1].samples) == 60


def test_loads_from_the_wrench_through_the_node(ros_context):
    """loads_from=wrench: the step's loads at the sensor's 500 Hz, rebuilt on the outline."""
    from lifespan_sim.wrist_sensor import SENSOR_RATE_HZ
    g = Spinning(ros_context, SimNode(context=ros_context, parameter_overrides=[
        Parameter('tool', value='tool1'), Parameter('loads_from', value='wrench')]))
    try:
        reset, step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
        assert g.call(reset, ResetEpisode.Request(seed=3)).success
        histories = []
        for _ in range(8):
            reply = g.call(step, StepEpisode.Request(action=[0.9, 0.0], flat_loads=True))
            assert reply.success, reply.message
            histories.append(get_history(reply, 'loads', min_samples=0))
        # 0.25 s per step at 500 Hz: 125 samples, not the physics rate's 60.
        assert all(h.n_samples == 125 for h in histories)
        assert np.median(np.diff(histories[-1].time)) == pytest.approx(1.0 / SENSOR_RATE_HZ)
        assert sum(len(h.sample) for h in histories) > 0
    finally:
        g.close()
    with pytest.raises(ValueError, match='loads_from'):
        SimNode(context=ros_context, parameter_overrides=[Parameter('loads_from',
                                                                    value='camera')])
