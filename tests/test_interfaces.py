"""Every interface type of lifespan_interfaces imports and survives a real service call."""

import math
import threading

from geometry_msgs.msg import Point, Vector3, Wrench
from lifespan_interfaces.msg import LoadSample, PointLoad
from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

CONTRACT = {
    PointLoad: {'point', 'force'},
    LoadSample: {'time', 'loads'},
    EstimateRul.Request: {'tool', 'history'},
    EstimateRul.Response: {'success', 'message', 'rul', 'max_damage', 'weakest_point',
                           'element_damage'},
    ResetEpisode.Request: {'seed'},
    ResetEpisode.Response: {'success', 'message', 'observation'},
    StepEpisode.Request: {'action'},
    StepEpisode.Response: {'success', 'message', 'observation', 'task_reward', 'terminated',
                           'truncated', 'task_success', 'loads', 'ee_wrench'},
}


@pytest.mark.parametrize('msg_type', list(CONTRACT), ids=lambda t: t.__name__)
def test_contract_fields_present(msg_type):
    assert CONTRACT[msg_type] <= set(msg_type.get_fields_and_field_types())


def _history():
    loads = [PointLoad(point=Point(x=0.01 * i, y=-0.02, z=0.0),
                       force=Vector3(x=1.5, y=-2.0 * i, z=0.0)) for i in range(3)]
    return [LoadSample(time=0.1, loads=loads), LoadSample(time=0.2, loads=[])]


def _echo_estimate(request, response):
    response.success = True
    response.message = request.tool
    response.rul = float(len(request.history))
    response.max_damage = request.history[0].loads[2].force.y
    response.weakest_point = request.history[0].loads[1].point
    response.element_damage = [s.time for s in request.history]
    return response


def _echo_reset(request, response):
    response.success = True
    response.observation = [float(request.seed), -math.inf]
    return response


def _echo_step(request, response):
    response.success = True
    response.observation = list(request.action)
    response.task_reward = float(sum(request.action))
    response.terminated = True
    response.loads = _history()
    response.ee_wrench = Wrench(force=Vector3(x=1.0, y=2.0, z=3.0))
    return response


def _call(node, executor, srv_type, name, request):
    client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done(), 'no reply from %s' % name
    return future.result()


def test_services_round_trip(ros_context):
    server = Node('contract_server', context=ros_context)
    client = Node('contract_client', context=ros_context)
    server.create_service(EstimateRul, 'estimate_rul', _echo_estimate)
    server.create_service(ResetEpisode, 'reset', _echo_reset)
    server.create_service(StepEpisode, 'step', _echo_step)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(server)
    executor.add_node(client)
    try:
        reply = _call(client, executor, EstimateRul, 'estimate_rul',
                      EstimateRul.Request(tool='tool3', history=_history()))
        assert reply.success and reply.message == 'tool3'
        assert reply.rul == 2.0
        assert reply.max_damage == -4.0
        assert (reply.weakest_point.x, reply.weakest_point.y) == (0.01, -0.02)
        assert list(reply.element_damage) == [0.1, 0.2]

        reply = _call(client, executor, ResetEpisode, 'reset', ResetEpisode.Request(seed=-7))
        assert reply.success and list(reply.observation) == [-7.0, -math.inf]

        reply = _call(client, executor, StepEpisode, 'step',
                      StepEpisode.Request(action=[0.25, -0.5, 1.0]))
        assert list(reply.observation) == [0.25, -0.5, 1.0]
        assert reply.task_reward == 0.75 and reply.terminated and not reply.truncated
        assert len(reply.loads) == 2 and len(reply.loads[0].loads) == 3
        assert reply.loads[0].loads[2].force.y == -4.0
        assert reply.ee_wrench.force.z == 3.0
    finally:
        executor.shutdown()
        server.destroy_node()
        client.destroy_node()


def test_empty_lists_round_trip(ros_context):
    """Edge case the wheels are fragile on: empty sequences and default values."""
    server = Node('empty_server', context=ros_context)
    server.create_service(StepEpisode, 'step', lambda req, resp: resp)
    client = Node('empty_client', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(server)
    executor.add_node(client)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        cli = client.create_client(StepEpisode, 'step')
        assert cli.wait_for_service(timeout_sec=5.0)
        future = cli.call_async(StepEpisode.Request())
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        assert done.wait(5.0)
        reply = future.result()
        assert not reply.success and list(reply.loads) == [] and list(reply.observation) == []
    finally:
        executor.shutdown()
        spinner.join(timeout=5.0)
        client.destroy_node()
        server.destroy_node()
