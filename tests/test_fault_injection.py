"""
Fault injection: real nodes in an in-process executor, fed bad files and broken internals.

Every file a node reads (the FEA cache, the damage ledger, tool YAML, the materials file)
is made corrupt, truncated, empty, of the wrong shape, or unreadable (a folder where the
file should be). A pybullet error is raised in the middle of a step, and exceptions are
raised where no core code expects them (a publisher, a service's core, a parameter
check). Each must give a clear error reply, or a recomputation for the cache, the node
must keep serving, and the next valid request must be answered correctly.
"""

import json
import math
import pathlib
import shutil
import time

from geometry_msgs.msg import WrenchStamped
from graph_harness import Spinning
from lifespan_fea.bench import sliding_history
from lifespan_fea.fea_node import FeaNode
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_interfaces.srv import EstimateRul, RecordExecution, ResetEpisode, StepEpisode
from lifespan_sim.sim_node import SimNode
from lifespan_tools.history import LoadHistory
from lifespan_tools.messages import history_to_msgs
from lifespan_tools.tool import MATERIALS_FILE, TOOLS_DIR
import numpy as np
import pybullet
import pytest
from rclpy.parameter import Parameter

KINDS = ('corrupt', 'truncated', 'empty', 'wrong shape', 'unreadable')


def spoil(path: pathlib.Path, kind: str, good: bytes, wrong_shape: bytes) -> None:
    """Replace ``path`` by a bad file of ``kind`` (``good`` is what it should hold)."""
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    if kind == 'corrupt':
        path.write_bytes(bytes(np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8)))
    elif kind == 'truncated':
        path.write_bytes(good[:len(good) // 2])
    elif kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'wrong shape':
        path.write_bytes(wrong_shape)
    else:                       # a folder where the file should be: reading it fails
        path.mkdir()


@pytest.fixture(scope='module')
def warm(tmp_path_factory):
    """Prepare a good FEA cache of tool1, a reference history and its RUL (fast path)."""
    cache = tmp_path_factory.mktemp('warm-cache')
    model = ToolModel.from_id('tool1', cache_dir=cache)
    history = sliding_history(120, 1.2)
    return {'cache_file': model.cache_path, 'history': history,
            'msgs': history_to_msgs(history), 'rul': estimate_rul(model, history).rul,
            'damage': estimate_rul(model, history).max_damage}


def fea_graph(context, tmp_path, warm_cache=None, **params):
    """fea_node with its cache, ledger and ``params``; ``warm_cache``: a cache file to copy."""
    if warm_cache is not None and not (tmp_path / 'cache' / warm_cache.name).exists():
        (tmp_path / 'cache').mkdir(exist_ok=True)
        shutil.copy(warm_cache, tmp_path / 'cache' / warm_cache.name)
    overrides = [Parameter('cache_dir', value=str(tmp_path / 'cache')),
                 Parameter('precompute_builtin', value=False),
                 Parameter('ledger_path', value=str(tmp_path / 'ledger.json'))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    g = Spinning(context, FeaNode(context=context, parameter_overrides=overrides))
    return g, g.client(EstimateRul, 'estimate_rul'), g.client(RecordExecution,
                                                              '/fea_node/record_execution')


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_cache_file_is_recomputed(ros_context, tmp_path, warm, kind):
    good = warm['cache_file'].read_bytes()
    cache_file = tmp_path / 'cache' / warm['cache_file'].name
    cache_file.parent.mkdir()
    # Wrong shape: a valid cache file of the right tool, one response row short.
    with np.load(warm['cache_file']) as data:
        arrays = dict(data)
    arrays['rows'] = arrays['rows'][:-1]
    np.savez(tmp_path / 'short.npz', **arrays)
    spoil(cache_file, kind, good, (tmp_path / 'short.npz').read_bytes())
    g, estimate, _ = fea_graph(ros_context, tmp_path)
    try:
        reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
        assert reply.success, reply.message
        assert reply.rul == pytest.approx(warm['rul'], rel=1e-9)
        if kind != 'unreadable':
            # Recomputed and written again, atomically: the next start reads it.
            assert ToolModel.from_id('tool1', cache_dir=cache_file.parent).loaded_from_cache
    finally:
        g.close()


LEDGER_WRONG_SHAPES = {
    'a list': b'[1, 2, 3]',
    'wrong types': json.dumps({'tool': 'tool1', 'executions': 'many',
                               'accumulated_damage': 'none'}).encode(),
}


@pytest.mark.parametrize('kind', KINDS + tuple(LEDGER_WRONG_SHAPES))
def test_a_bad_ledger_is_refused_and_the_node_keeps_serving(ros_context, tmp_path, warm,
                                                            kind):
    ledger = tmp_path / 'ledger.json'
    g, estimate, record = fea_graph(ros_context, tmp_path, warm['cache_file'])
    try:
        first = g.call(record, RecordExecution.Request(tool='tool1', history=warm['msgs']))
        assert first.success, first.message
        good = ledger.read_bytes()
        if kind in LEDGER_WRONG_SHAPES:
            spoil(ledger, 'wrong shape', good, LEDGER_WRONG_SHAPES[kind])
        else:
            spoil(ledger, kind, good, b'{"executions": 1}')
        # A new node reads the ledger afresh (a running one keeps its own state).
        g.close()
        g, estimate, record = fea_graph(ros_context, tmp_path, warm['cache_file'])
        reply = g.call(record, RecordExecution.Request(tool='tool1', history=warm['msgs']))
        assert not reply.success and str(ledger) in reply.message, reply.message
        reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
        assert reply.success and reply.rul == pytest.approx(warm['rul'], rel=1e-9)
        # The bad ledger was left as it was (nothing is lost); once it is replaced by
        # the good one, recording continues from it.
        assert ledger.exists()
        spoil(ledger, 'wrong shape', good, good)
        reply = g.call(record, RecordExecution.Request(tool='tool1', history=warm['msgs']))
        assert reply.success and reply.executions == 2, reply.message
        assert reply.accumulated_damage == pytest.approx(2 * warm['damage'], rel=1e-9)
    finally:
        g.close()


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_tool_file_is_refused_by_fea_node(ros_context, tmp_path, warm, kind):
    good = (TOOLS_DIR / 'tool1.yaml').read_bytes()
    bad = tmp_path / 'user_tool.yaml'
    spoil(bad, kind, good, b'- just\n- a list\n')
    g, estimate, _ = fea_graph(ros_context, tmp_path, warm['cache_file'])
    try:
        reply = g.call(estimate, EstimateRul.Request(tool=str(bad), history=warm['msgs']))
        assert not reply.success and 'user_tool.yaml' in reply.message, reply.message
        spoil(bad, 'wrong shape', good, good)
        reply = g.call(estimate, EstimateRul.Request(tool=str(bad), history=warm['msgs']))
        assert reply.success and reply.rul == pytest.approx(warm['rul'], rel=1e-9)
    finally:
        g.close()


INLINE_TOOL = """
name: inline_tool
thickness: 0.005
material: {youngs_modulus_pa: 2.0e9, poissons_ratio: 0.35, density_kg_m3: 1070,
           basquin_a: 1e62, basquin_b: 8}
regions:
  - polygon: [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.10], [-0.01, 0.10]]
mount:
  polygon: [[-0.011, -0.011], [0.011, -0.011], [0.011, 0.011], [-0.011, 0.011]]
"""


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_materials_file_is_refused_by_fea_node(ros_context, tmp_path, warm, kind):
    good = MATERIALS_FILE.read_bytes()
    materials = tmp_path / 'materials.yaml'
    spoil(materials, kind, good, b'asa: [1, 2, 3]\n')
    inline = tmp_path / 'inline_tool.yaml'
    inline.write_text(INLINE_TOOL)
    push = history_to_msgs(LoadHistory.from_arrays(
        [0.0, 0.5, 1.0], [1], [[0.0, 0.10, 0.0]], [[2.0, 0.0, 0.0]]))
    g, estimate, _ = fea_graph(ros_context, tmp_path, warm['cache_file'],
                               materials_file=str(materials))
    try:
        reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
        assert not reply.success and 'materials.yaml' in reply.message, reply.message
        # A tool with its material inline does not need the file.
        reply = g.call(estimate, EstimateRul.Request(tool=str(inline), history=push))
        assert reply.success and reply.rul > 0, reply.message
        spoil(materials, 'wrong shape', good, good)
        reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
        assert reply.success and reply.rul == pytest.approx(warm['rul'], rel=1e-9)
    finally:
        g.close()


def test_an_unexpected_exception_in_fea_node_is_answered(ros_context, tmp_path, warm,
                                                         monkeypatch):
    g, estimate, record = fea_graph(ros_context, tmp_path, warm['cache_file'])
    node = g.nodes[0]
    try:
        original = node.service.estimate
        monkeypatch.setattr(node.service, 'estimate',
                            lambda *a, **k: {}['a key nobody expects'])
        for _ in range(3):
            reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
            assert not reply.success and 'KeyError' in reply.message
        monkeypatch.setattr(node.service, 'estimate', original)
        reply = g.call(estimate, EstimateRul.Request(tool='tool1', history=warm['msgs']))
        assert reply.success and reply.rul == pytest.approx(warm['rul'], rel=1e-9)
        assert node.guard.failures == 3
        result = node.set_parameters([Parameter('tool', value='tool2')])[0]
        assert not result.successful and 'read-only' in result.reason
    finally:
        g.close()


# -- sim_node ---------------------------------------------------------------------------
@pytest.fixture
def sim(ros_context):
    g = Spinning(ros_context, SimNode(context=ros_context))
    g.reset, g.step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
    g.node = g.nodes[0]
    yield g
    g.close()


def episode(g, seed=4, steps=4):
    """Reset with ``seed`` and take ``steps`` steps: the observations, or a failed reply."""
    reply = g.call(g.reset, ResetEpisode.Request(seed=seed))
    assert reply.success, reply.message
    out = [list(reply.observation)]
    for _ in range(steps):
        reply = g.call(g.step, StepEpisode.Request(action=[1.0, 0.2]))
        if not reply.success:
            return reply
        out.append(list(reply.observation))
    return out


def test_a_pybullet_error_mid_step_ends_the_episode_cleanly(sim, monkeypatch):
    reference = episode(sim)
    env = sim.node.env
    real = env.client.stepSimulation
    calls = {'n': 0}

    def failing():
        calls['n'] += 1
        if calls['n'] == 70:           # inside the second step (60 substeps per step)
            raise pybullet.error('injected: physics server crashed')
        return real()
    monkeypatch.setattr(env.client, 'stepSimulation', failing)
    reply = episode(sim)
    assert not reply.success and 'injected' in reply.message and 'reset' in reply.message
    reply = sim.call(sim.step, StepEpisode.Request(action=[1.0, 0.0]))
    assert not reply.success and 'reset' in reply.message       # the episode is over
    assert episode(sim) == reference            # a new episode is exactly as before


def test_a_failing_publisher_does_not_lose_the_step(sim, monkeypatch):
    sim.subscribe(WrenchStamped, '/sim_node/wrench')   # sim_node publishes to listeners only
    deadline = time.monotonic() + 10.0
    while not sim.node.wrench_pub.get_subscription_count() and time.monotonic() < deadline:
        time.sleep(0.05)
    reference = episode(sim)

    def broken(msg):
        raise RuntimeError('injected: publisher failed')
    monkeypatch.setattr(sim.node.wrench_pub, 'publish', broken)
    sim.call(sim.reset, ResetEpisode.Request(seed=4))
    reply = sim.call(sim.step, StepEpisode.Request(action=[1.0, 0.2]))
    assert reply.success and 'publishing' in reply.message and 'injected' in reply.message
    assert list(reply.observation) == reference[1]
    monkeypatch.undo()
    assert episode(sim) == reference


def test_an_unexpected_exception_in_sim_node_is_answered(sim, monkeypatch):
    reference = episode(sim)
    monkeypatch.setattr(sim.node.sim, 'step', lambda action: [][0])
    sim.call(sim.reset, ResetEpisode.Request(seed=4))
    reply = sim.call(sim.step, StepEpisode.Request(action=[1.0, 0.2]))
    assert not reply.success and 'IndexError' in reply.message
    monkeypatch.undo()
    assert episode(sim) == reference


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_tool_file_is_refused_by_sim_node(sim, tmp_path, kind):
    reference = episode(sim)
    good = (TOOLS_DIR / 'tool1.yaml').read_bytes()
    bad = tmp_path / 'user_tool.yaml'
    spoil(bad, kind, good, b'name: [not, a, name]\n')
    result = sim.node.set_parameters([Parameter('tool', value=str(bad))])[0]
    assert not result.successful and 'user_tool.yaml' in result.reason, result.reason
    assert sim.node.get_parameter('tool').value == 'tool1'
    assert sim.node.env.config.tool == 'tool1'
    assert episode(sim) == reference
    spoil(bad, 'wrong shape', good, good)
    assert sim.node.set_parameters([Parameter('tool', value=str(bad))])[0].successful
    assert sim.node.env.config.tool == str(bad)
    assert episode(sim) == reference            # the same tool, from a user's file


def test_a_refused_request_changes_nothing(sim):
    """Setting tool and then a read-only parameter in one request: neither is applied."""
    env = sim.node.env
    result = sim.node.set_parameters_atomically([Parameter('tool', value='tool2'),
                                                 Parameter('seed', value=5)])
    assert not result.successful
    assert sim.node.get_parameter('tool').value == 'tool1'
    assert sim.node.env is env and env.config.tool == 'tool1'
    result = sim.node.set_parameters_atomically([Parameter('tool', value='tool2'),
                                                 Parameter('tool', value='no_such')])
    assert not result.successful and sim.node.env is env


def test_exceptions_in_parameter_callbacks_are_answered(sim, monkeypatch):
    reference = episode(sim)
    monkeypatch.setattr(sim.node, '_check_tool', lambda tool: math.sqrt(-1))
    result = sim.node.set_parameters([Parameter('tool', value='tool2')])[0]
    assert not result.successful and 'ValueError' in result.reason
    monkeypatch.undo()
    assert episode(sim) == reference
    # A failure while applying a validated change leaves the node without a tool, saying
    # why, until a usable one is set.
    monkeypatch.setattr(sim.node, '_use_tool', lambda tool: {}['boom'])
    assert sim.node.set_parameters([Parameter('tool', value='tool2')])[0].successful
    reply = sim.call(sim.reset, ResetEpisode.Request(seed=4))
    assert not reply.success and 'KeyError' in reply.message
    monkeypatch.undo()
    assert sim.node.set_parameters([Parameter('tool', value='tool1')])[0].successful
    assert episode(sim) == reference
