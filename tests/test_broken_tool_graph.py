"""
The damage ledger breaks the sim's tool.

fea_node's ~/tool_broken and sim_node's tool_broken_topic, through real services and
topics in an in-process executor.

A materials file with a tiny Basquin a makes one push break Tool1 (accumulated damage far
above 1). The next episode's push then touches nothing: no loads, the object stays, the
task fails, as a broken tool would on the robot.
"""

import time

from graph_harness import Spinning
from lifespan_fea.fea_node import FeaNode
from lifespan_interfaces.srv import RecordExecution, ResetEpisode, StepEpisode
from lifespan_sim.scripted import offset_policy
from lifespan_sim.sim_node import SimNode
from lifespan_tools.history import LoadHistory
from lifespan_tools.messages import get_history, set_history
from lifespan_tools.tool import MATERIALS_FILE
from rclpy.parameter import Parameter
from std_msgs.msg import Bool


def _push(call, reset, step, seed):
    """One scripted front-face push; return (success, [LoadHistory of each step])."""
    r = call(reset, ResetEpisode.Request(seed=seed))
    assert r.success, r.message
    obs, histories = r.observation, []
    for _ in range(40):
        s = call(step, StepEpisode.Request(action=[float(v) for v in offset_policy(obs, 0.0)],
                                           flat_loads=True))
        assert s.success, s.message
        histories.append(get_history(s, 'loads', min_samples=0))
        obs = s.observation
        if s.terminated or s.truncated:
            return bool(s.task_success), histories
    return False, histories


def test_a_ledger_that_reaches_one_breaks_the_sims_tool(ros_context, tmp_path):
    text = MATERIALS_FILE.read_text().replace('basquin_a: 1e62', 'basquin_a: 1e40')
    assert 'basquin_a: 1e40' in text
    materials = tmp_path / 'weak.yaml'
    materials.write_text(text)
    g = Spinning(ros_context,
                 SimNode(context=ros_context, parameter_overrides=[
                     Parameter('tool', value='tool1'),
                     Parameter('tool_broken_topic', value='/fea_node/tool_broken')]),
                 FeaNode(context=ros_context, parameter_overrides=[
                     Parameter('cache_dir', value=str(tmp_path / 'cache')),
                     Parameter('precompute_builtin', value=False),
                     Parameter('materials_file', value=str(materials)),
                     Parameter('ledger_path', value=str(tmp_path / 'ledger.json'))]))
    try:
        seen = g.subscribe(Bool, '/fea_node/tool_broken')
        reset, step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
        record = g.client(RecordExecution, '/fea_node/record_execution')
        ok, histories = _push(g.call, reset, step, 4)
        loads = [h for h in histories if len(h.force)]
        assert ok and loads
        request = RecordExecution.Request(tool='tool1', execution_id=1)
        set_history(request, 'history', LoadHistory.concat(histories), nested=False)
        reply = g.call(record, request)
        assert reply.success, reply.message
        assert reply.broken and reply.accumulated_damage > 1.0
        for _ in range(100):
            if seen:
                break
            time.sleep(0.05)
        assert seen and seen[-1].data is True
        ok_after, after = _push(g.call, reset, step, 4)
        assert not ok_after
        assert all(len(h.force) == 0 for h in after)
    finally:
        g.close()
