"""
The quick scripted pipeline (`make demo-quick`): the lifespan pipeline through the graph.

1. sim_node (pybullet UR5e + tool, Object-Moving) and fea_node run in one process on one
   executor with a real RMW. A client drives three scripted strategies (front-face pushes
   at different places on the face) through ``reset`` / ``step``, collects the tool loads
   from every step reply and asks ``estimate_rul`` for the tool's RUL under each episode.
   Then the same for Door-Opening (sim_node with task door_opening): three scripted ways
   of pressing the handle and pulling the door open, with Tool1 and Tool2.
2. Reference pushes: for every built-in tool a front and a side push (480 samples) go to
   ``estimate_rul``; heat-maps (stress at the peak, damage, RUL) are written to out/demo/.
3. Three executions of one physical tool are recorded in a damage ledger through
   ``~/record_execution``.
"""

import pathlib
import sys
import tempfile
import threading
import time

from lifespan_fea import plots
from lifespan_fea.fea_node import FeaNode
from lifespan_fea.pushes import push_history
from lifespan_interfaces.srv import EstimateRul, RecordExecution, ResetEpisode, StepEpisode
from lifespan_sim.scripted import DOOR_STRATEGIES, front_face, offset_policy
from lifespan_sim.sim_node import SimNode
from lifespan_tools.guard import call as guarded_call
from lifespan_tools.messages import history_to_msgs
from lifespan_tools.tool import load_tool
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

OUT = pathlib.Path(__file__).resolve().parents[1] / 'out' / 'demo'
TOOLS = ['tool1', 'tool2', 'tool3', 'tool4', 'tool1_notched', 'tool2_notched']


def call(client, request):
    try:
        return guarded_call(client, request, timeout_s=300.0)
    except TimeoutError as exc:
        raise RuntimeError(str(exc)) from exc


def episode(reset, step, estimate, tool_id: str, policy, max_steps: int = 1000):
    """
    One episode through sim_node's reset/step, then its RUL through estimate_rul.

    ``policy(k, observation)`` gives the k-th action. Returns the last step reply, the
    number of steps, the loads and the RUL reply; raises RuntimeError on a failed call. A
    step the robot's safety envelope stopped ends the episode with its loads (a failed
    execution).
    """
    obs = call(reset, ResetEpisode.Request(seed=0)).observation
    history, steps, reply = [], 0, None
    while steps < max_steps:
        reply = call(step, StepEpisode.Request(
            action=[float(a) for a in policy(steps, obs)]))
        if not reply.success and not reply.envelope_stop:
            raise RuntimeError('step: %s' % reply.message)
        steps += 1
        obs = reply.observation
        history.extend(reply.loads)
        if reply.terminated or reply.truncated:
            break
    rul = call(estimate, EstimateRul.Request(tool=tool_id, history=history))
    if not rul.success:
        raise RuntimeError('estimate_rul: %s' % rul.message)
    return reply, steps, history, rul


def on_sim_node(context, executor, client, parameters, run) -> None:
    """Start a sim_node with ``parameters``, call ``run(reset, step)``, then remove it."""
    reset = client.create_client(ResetEpisode, 'reset')
    step = client.create_client(StepEpisode, 'step')
    sim = SimNode(context=context, parameter_overrides=parameters)
    executor.add_node(sim)
    try:
        reset.wait_for_service(timeout_sec=10.0)
        run(reset, step)
    finally:
        executor.remove_node(sim)
        sim.destroy_node()
        client.destroy_client(reset)
        client.destroy_client(step)


def simulated_strategies(context, executor, client, estimate) -> None:
    """Scripted Object-Moving episodes through sim_node, RUL through fea_node."""
    print('Object-Moving in pybullet through sim_node reset/step, RUL through estimate_rul')
    print('%-7s %-30s %8s %6s %9s %12s' % ('tool', 'front-face contact', 'success', 'steps',
                                           'contacts', 'RUL'))
    for tool_id in ('tool1', 'tool2'):
        lo, hi = front_face(load_tool(tool_id))

        def run(reset, step):
            for label, u in (('near the left end', lo + 0.15 * (hi - lo)),
                             ('centre', 0.5 * (lo + hi)),
                             ('near the right end', hi - 0.15 * (hi - lo))):
                reply, steps, history, rul = episode(
                    reset, step, estimate, tool_id, lambda k, obs: offset_policy(obs, u))
                contacts = sum(len(s.loads) for s in history)
                print('%-7s %-30s %8s %6d %9d %12.4g' % (
                    tool_id, '%s (x = %+.0f mm)' % (label, u * 1e3), reply.task_success,
                    steps, contacts, rul.rul))
        on_sim_node(context, executor, client, [Parameter('tool', value=tool_id)], run)


def door_strategies(context, executor, client, estimate) -> None:
    """Scripted Door-Opening episodes through sim_node (task door_opening), RUL too."""
    print('\nDoor-Opening in pybullet through sim_node reset/step, RUL through estimate_rul')
    print('%-7s %-32s %8s %6s %10s %12s' % ('tool', 'strategy', 'success', 'steps',
                                            'door (deg)', 'RUL'))
    for tool_id in ('tool1', 'tool2'):

        def run(reset, step):
            for name, actions in DOOR_STRATEGIES.items():
                reply, steps, _, rul = episode(reset, step, estimate, tool_id,
                                               lambda k, obs: actions[k], len(actions))
                print('%-7s %-32s %8s %6d %10.1f %12.4g' % (
                    tool_id, name, reply.task_success, steps,
                    np.degrees(reply.observation[4]), rul.rul))
        on_sim_node(context, executor, client, [Parameter('tool', value=tool_id),
                                                Parameter('task', value='door_opening')],
                    run)


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    context = Context()
    rclpy.init(context=context)
    ledger = pathlib.Path(tempfile.mkdtemp()) / 'tool1-ledger.json'
    fea = FeaNode(context=context, parameter_overrides=[
        Parameter('precompute_builtin', value=False),
        Parameter('full_damage_map', value=True),
        Parameter('ledger_path', value=str(ledger))])
    client = Node('demo_client', context=context)
    estimate = client.create_client(EstimateRul, 'estimate_rul')
    record = client.create_client(RecordExecution, '/fea_node/record_execution')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(fea)
    executor.add_node(client)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        estimate.wait_for_service(timeout_sec=10.0)
        try:
            simulated_strategies(context, executor, client, estimate)
            door_strategies(context, executor, client, estimate)
        except RuntimeError as exc:
            print(exc)
            return 1
        print('\nRUL (executions left) of each tool under one reference push, via estimate_rul')
        print('%-15s %14s %14s %10s %9s' % ('tool', 'front push', 'side push', 'ratio',
                                            'time (s)'))
        for tool_id in TOOLS:
            tool = load_tool(tool_id)
            ruls = {}
            t0 = time.perf_counter()
            for side in ('front', 'side'):
                history = push_history(tool, side)
                reply = call(estimate, EstimateRul.Request(tool=tool_id,
                                                           history=history_to_msgs(history)))
                if not reply.success:
                    print('%s %s: %s' % (tool_id, side, reply.message))
                    return 1
                ruls[side] = reply.rul
                plots.episode_figures(fea.service.model_for(tool_id), history,
                                      np.asarray(reply.element_damage),
                                      OUT / ('%s_%s' % (tool_id, side)),
                                      '%s, %s push' % (tool_id, side))
            ratio = max(ruls.values()) / min(ruls.values())
            print('%-15s %14.4g %14.4g %10.3g %9.2f' % (tool_id, ruls['front'], ruls['side'],
                                                        ratio, time.perf_counter() - t0))
        print('\nA damage ledger for one physical tool1, side pushes (%s):' % ledger)
        history = history_to_msgs(push_history(load_tool('tool1'), 'side', peak_force_n=25.0))
        for _ in range(3):
            r = call(record, RecordExecution.Request(tool='tool1', history=history))
            if not r.success:
                print('record_execution: %s' % r.message)
                return 1
            print('  execution %d: accumulated damage %.4g, predicted executions left %.4g, '
                  'weakest point (%.1f, %.1f) mm' % (r.executions, r.accumulated_damage,
                                                     r.executions_left,
                                                     r.weakest_point.x * 1e3,
                                                     r.weakest_point.y * 1e3))
        print('\nHeat-maps: %s' % OUT)
    finally:
        executor.shutdown()
        spinner.join(timeout=10.0)
        fea.destroy_node()
        client.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    sys.exit(main())
