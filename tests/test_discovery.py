"""
DDS discovery on the host, a domain per graph, no unsecured arm, a valid keystore.

Discovery stays on the host; each graph has a domain of its own; the arm is not served
to the network unsecured; the hardware graph's keystore is valid and names its clients.

Two graphs are started at the same moment as ``lifespan-bringup`` processes and looked at
from outside, on each domain. A two-node graph runs inside a network namespace that has
only the loopback. The keystore is checked with openssl: each certificate against the CA,
each signed document against its XML, each subject against its grant.
"""

import csv
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

from lifespan_bringup_py import graph_config, keystore, orchestrator
from lifespan_tools import discovery
from project_paths import ROOT
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

BRINGUP = [str(ROOT / 'env' / 'ros2-run'), 'lifespan_bringup_py', 'lifespan-bringup']
HOST = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


# -- the rule, on plain environments --------------------------------------------------


@pytest.mark.parametrize('environ, host_only', [
    ({}, False),                                                    # Jazzy's default: SUBNET
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}, False),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}, False),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'localhost'}, True),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}, True),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '127.0.0.1'}, True),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '192.168.1.5'},
     False),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'NEARBY'}, False),
])
def test_what_reaches_beyond_the_host(environ, host_only):
    assert discovery.reach(environ)[0] is host_only


def test_the_suite_runs_on_the_host_and_refuses_a_context_that_would_not(monkeypatch):
    assert discovery.reach(os.environ) == (True, 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    with pytest.raises(RuntimeError, match='discovers beyond the host'):
        rclpy.init(context=Context())


def test_the_project_environment_keeps_discovery_on_the_host():
    """env/run.sh (make test, make demo, make bench, ros2-run, .ci/run) sets LOCALHOST."""
    env = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.0.0.9')
    out = subprocess.run([str(ROOT / 'env' / 'run.sh'), 'sh', '-c',
                          'echo "$ROS_AUTOMATIC_DISCOVERY_RANGE|$ROS_STATIC_PEERS"'],
                         capture_output=True, text=True, env=env, check=True).stdout
    assert out.strip() == 'LOCALHOST|'
    for make_target in ('test', 'demo', 'bench', 'test-slow', 'reproduce'):
        recipe = re.search(r'^%s:.*\n((?:\t.*\n)+)' % re.escape(make_target),
                           (ROOT / 'Makefile').read_text(), re.M).group(1)
        assert '$(RUN)' in recipe or 'env/ros2-run' in recipe, make_target
    assert 'make test' in (ROOT / '.ci' / 'run').read_text()
    installed = ROOT / 'ros_ws' / 'install' / 'lifespan_tools' / 'share' / 'lifespan_tools' / \
        'environment' / 'host_discovery.sh'
    assert installed.is_file()          # the file ros2 run users source


def test_graph_environment_and_config():
    config = graph_config.from_mapping({'graph': 'g', 'nodes': {'sim_node': {}}})
    assert config.discovery_range == 'LOCALHOST' and config.domain_id is None
    assert orchestrator.graph_environment(config, 17) == {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '',
        'ROS_DOMAIN_ID': '17'}
    wide = graph_config.from_mapping({'graph': 'g', 'nodes': {'sim_node': {}},
                                      'discovery_range': 'subnet', 'domain_id': 40,
                                      'static_peers': ['robot-pc']})
    assert orchestrator.graph_environment(wide, 40) == {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': 'robot-pc',
        'ROS_DOMAIN_ID': '40'}
    assert graph_config.from_mapping({'graph': 'g', 'nodes': {'sim_node': {}},
                                      'domain_id': 40}, domain_id='auto').domain_id is None
    for bad, match in (({'discovery_range': 'EVERYWHERE'}, 'discovery range must be'),
                       ({'domain_id': 300}, r'domain_id must be an integer in \[0, 232\]'),
                       ({'domain_id': 'five'}, 'domain_id must be'),
                       ({'static_peers': 'robot-pc'}, 'static_peers must be a list')):
        with pytest.raises(graph_config.ConfigError, match=match):
            graph_config.from_mapping(dict({'graph': 'g', 'nodes': {'sim_node': {}}}, **bad))


def test_domain_leases_are_exclusive_across_processes(tmp_path):
    child = subprocess.Popen([sys.executable, '-c', (
        'import sys, time\n'
        'from lifespan_tools.discovery import DomainLease\n'
        'lease = DomainLease.claim(pool=range(5, 9), lock_dir=sys.argv[1])\n'
        'print(lease.domain_id, flush=True)\n'
        'time.sleep(60)\n'), str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        held = int(child.stdout.readline())
        assert held == 5
        with discovery.DomainLease.claim(pool=range(5, 9), lock_dir=str(tmp_path)) as mine:
            assert mine.domain_id == 6
            with pytest.raises(discovery.DiscoveryError, match='domain 5 is taken'):
                discovery.DomainLease.claim(5, lock_dir=str(tmp_path))
        with pytest.raises(discovery.DiscoveryError, match='every domain id of 5-5'):
            discovery.DomainLease.claim(pool=range(5, 6), lock_dir=str(tmp_path))
    finally:
        child.kill()
        child.wait()
    # a killed graph leaves its domain free
    assert discovery.DomainLease.claim(5, lock_dir=str(tmp_path)).domain_id == 5


# -- graphs on one host ---------------------------------------------------------------


def _start(config: pathlib.Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(BRINGUP + [str(config), *args], stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ, OMP_NUM_THREADS='1'))


def _domain_when_ready(proc: subprocess.Popen, timeout_s: float = 120.0):
    """Return (domain, lines) once the graph says its servers are ready."""
    lines, domain, deadline = [], None, time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        found = re.search(r'DDS domain (\d+), discovery (\w+)', line)
        if found:
            domain = int(found.group(1))
            assert found.group(2) == 'LOCALHOST'
        if ' ready ' in line:
            return domain, lines
    raise AssertionError('the graph did not get ready: %s' % ''.join(lines))


def _nodes_seen(domain: int, wait_s: float = 3.0):
    """Return the node names an outside participant on ``domain`` sees."""
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = Node('outside_observer', context=context)
        time.sleep(wait_s)              # discovery on the loopback takes well under this
        names = [n for n, _ in node.get_node_names_and_namespaces()]
        node.destroy_node()
        return names
    finally:
        rclpy.try_shutdown(context=context)


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def test_two_graphs_started_at_once_do_not_see_each_other(tmp_path):
    config = tmp_path / 'serve.yaml'
    config.write_text('graph: serve\nmode: one_process\nnodes:\n  sim_node: {}\n')
    a, b = _start(config), _start(config)          # the same namespace, the same moment
    try:
        (da, _), (db, _) = _domain_when_ready(a), _domain_when_ready(b)
        assert da != db and 0 not in (da, db)
        for domain in (da, db):
            assert _nodes_seen(domain).count('sim_node') == 1
    finally:
        _stop(a)
        _stop(b)


def _train_yaml(path, out, seed):
    path.write_text('\n'.join([
        'graph: tiny', 'mode: one_process', 'task: object_moving', 'tool: tool1', 'nodes:',
        '  sim_node: {}', '  fea_node: {precompute_builtin: false}',
        '  learner_node: {method: ours, seed: %d, timesteps: 120, learning_starts: 60, '
        'checkpoint_every: 4, tensorboard: false, out_dir: %s}' % (seed, out), '']))
    return path


def _episodes(out):
    with open(out / 'episodes.csv') as fh:
        return list(csv.DictReader(fh))


def test_two_training_graphs_started_at_once_train_without_crossing(tmp_path):
    """Demo-style: two learners, same namespace, same moment; each as if it ran alone."""
    runs = {seed: tmp_path / ('s%d' % seed) for seed in (0, 1)}
    procs = [_start(_train_yaml(tmp_path / ('s%d.yaml' % s), out, s))
             for s, out in runs.items()]
    for proc in procs:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    alone = tmp_path / 'alone'
    proc = _start(_train_yaml(tmp_path / 'alone.yaml', alone, 0))
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert _episodes(runs[0]) == _episodes(alone)
    assert _episodes(runs[0]) != _episodes(runs[1])


@pytest.mark.skipif(shutil.which('unshare') is None, reason='no unshare (util-linux)')
def test_a_two_node_graph_works_in_a_namespace_with_only_the_loopback(tmp_path):
    """sim_node and fea_node as two processes, a client calling both, no network at all."""
    probe = subprocess.run(['unshare', '-rn', 'true'], capture_output=True)
    if probe.returncode != 0:
        pytest.skip('network namespaces are not allowed here: %s' % probe.stderr.decode())
    config = tmp_path / 'two.yaml'
    config.write_text('graph: two\nmode: processes\ntask: object_moving\ntool: tool1\n'
                      'nodes:\n  sim_node: {}\n  fea_node: {precompute_builtin: false}\n')
    client = tmp_path / 'client.py'
    client.write_text('\n'.join([
        'import subprocess, sys, time',
        'import rclpy',
        'from rclpy.node import Node',
        'from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode',
        'graph = subprocess.Popen(sys.argv[1:] + ["--domain-id", "77"])',
        'rclpy.init(domain_id=77)',
        'node = Node("netns_client")',
        'def call(cli, req):',
        '    assert cli.wait_for_service(timeout_sec=120), cli.srv_name',
        '    f = cli.call_async(req)',
        '    rclpy.spin_until_future_complete(node, f, timeout_sec=60)',
        '    return f.result()',
        'try:',
        '    r = call(node.create_client(ResetEpisode, "reset"), ResetEpisode.Request(seed=1))',
        '    s = call(node.create_client(StepEpisode, "step"),',
        '             StepEpisode.Request(action=[1.0, 0.0]))',
        '    e = call(node.create_client(EstimateRul, "estimate_rul"),',
        '             EstimateRul.Request(tool="tool1", history=s.loads))',
        '    print("RESULT", r.success, s.success, e.success, len(r.observation),',
        '          s.message, e.message, flush=True)',
        'finally:',
        '    node.destroy_node(); rclpy.try_shutdown()',
        '    graph.send_signal(2); graph.wait(timeout=20)',
        '']))
    script = 'ip link set lo up && exec "$@"'
    done = subprocess.run(
        ['unshare', '-rn', 'sh', '-c', script, 'sh', str(ROOT / 'env' / 'run.sh'),
         sys.executable, str(client), *BRINGUP, str(config)],
        capture_output=True, text=True, timeout=300)
    assert 'RESULT True True True' in done.stdout, done.stdout + done.stderr
    links = subprocess.run(['unshare', '-rn', 'sh', '-c', 'ip link set lo up && ip -o link'],
                           capture_output=True, text=True, check=True).stdout
    assert [line.split(':')[1].strip() for line in links.splitlines()] == ['lo']


# -- the arm is not served to the network unsecured ------------------------------------


def _hardware(context, **params):
    from lifespan_sim.hardware_node import HardwareNode
    overrides = [Parameter('fake_robot', value=True)] + [
        Parameter(k, value=v) for k, v in params.items()]
    return HardwareNode(context=context, parameter_overrides=overrides)


def test_hardware_node_refuses_a_network_wide_range_without_security(ros_context,
                                                                     monkeypatch):
    for environ in ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}, {},
                    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                     'ROS_STATIC_PEERS': '192.168.0.20'},
                    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_SECURITY_ENABLE': 'true',
                     'ROS_SECURITY_STRATEGY': 'Permissive'}):
        for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
                    'ROS_SECURITY_ENABLE', 'ROS_SECURITY_STRATEGY', 'ROS_SECURITY_KEYSTORE'):
            monkeypatch.delenv(key, raising=False)
        for key, value in environ.items():
            monkeypatch.setenv(key, value)
        with pytest.raises(ValueError, match='ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.*'
                           'ROS_SECURITY_STRATEGY=Enforce.*network_waiver'):
            _hardware(ros_context)


def test_hardware_node_serves_on_the_host_with_security_or_with_a_logged_waiver(
        ros_context, monkeypatch, tmp_path):
    node = _hardware(ros_context)          # the suite's LOCALHOST
    node.destroy_node()
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    (tmp_path / 'enclaves').mkdir()
    with monkeypatch.context() as m:
        m.setenv('ROS_SECURITY_ENABLE', 'true')
        m.setenv('ROS_SECURITY_STRATEGY', 'Enforce')
        m.setenv('ROS_SECURITY_KEYSTORE', str(tmp_path))
        _hardware(ros_context).destroy_node()
    allowed, message = discovery.network_exposure(os.environ, 'lab bench, isolated switch')
    assert allowed and message.startswith('WAIVER') and 'isolated switch' in message
    _hardware(ros_context, network_waiver='lab bench, isolated switch').destroy_node()


def test_the_hardware_executable_refuses_before_its_context_starts():
    exe = ROOT / 'ros_ws' / 'install' / 'lifespan_sim' / 'lib' / 'lifespan_sim' / \
        'hardware_node'
    env = dict(os.environ, LIFESPAN_DISCOVERY_RANGE='SUBNET')   # the environment file's
    done = subprocess.run([str(ROOT / 'env' / 'run.sh'), str(exe), '--ros-args', '-p',
                           'fake_robot:=true'], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert 'refusing to serve the arm to the network' in done.stderr
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in done.stderr


# -- the keystore ---------------------------------------------------------------------


def _openssl(*args, **kw):
    return subprocess.run(['openssl', *args], capture_output=True, text=True, **kw)


#: the OMG DDS Security documents' element order, the part a keystore must follow
_SEQUENCES = {
    'grant': ['subject_name', 'validity', 'allow_rule', 'default'],
    'validity': ['not_before', 'not_after'],
    'allow_rule': ['domains', 'publish', 'subscribe'],
    'domain_rule': ['domains', 'allow_unauthenticated_participants',
                    'enable_join_access_control', 'discovery_protection_kind',
                    'liveliness_protection_kind', 'rtps_protection_kind',
                    'topic_access_rules'],
    'topic_rule': ['topic_expression', 'enable_discovery_protection',
                   'enable_liveliness_protection', 'enable_read_access_control',
                   'enable_write_access_control', 'metadata_protection_kind',
                   'data_protection_kind'],
}


def _check_order(element):
    for child in element:
        _check_order(child)
    if element.tag in _SEQUENCES:
        assert [c.tag for c in element] == _SEQUENCES[element.tag], element.tag


@pytest.fixture(scope='module')
def store(tmp_path_factory):
    if shutil.which('openssl') is None:
        pytest.skip('no openssl')
    path = tmp_path_factory.mktemp('keystore')
    done = subprocess.run(BRINGUP[:2] + ['lifespan-keystore', 'create', str(path),
                                         '--domain-id', '42', '--namespace', 'lab'],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return path


def test_the_keystore_is_signed_by_its_ca(store):
    ca = store / 'public' / 'ca.cert.pem'
    text = _openssl('x509', '-in', str(ca), '-noout', '-text', check=True).stdout
    assert 'CA:TRUE' in text and 'prime256v1' in text
    governance = store / 'enclaves' / 'governance.xml'
    assert ET.fromstring(governance.read_text()).find('domain_access_rules') is not None
    _check_order(ET.fromstring(governance.read_text()))
    assert ET.fromstring(governance.read_text()).find('.//domains/id').text == '42'
    for enclave in keystore.GRAPH:
        folder = store / 'enclaves' / 'lifespan' / enclave
        assert _openssl('verify', '-CAfile', str(ca), str(folder / 'cert.pem'),
                        check=True).stdout.strip().endswith('OK')
        subject = _openssl('x509', '-in', str(folder / 'cert.pem'), '-noout', '-subject',
                           '-nameopt', 'RFC2253', check=True).stdout.strip()
        assert subject == 'subject=CN=/lifespan/%s' % enclave
        for name in ('permissions', 'governance'):
            signed = _openssl('smime', '-verify', '-in', str(folder / ('%s.p7s' % name)),
                              '-CAfile', str(folder / 'permissions_ca.cert.pem'), '-text')
            assert signed.returncode == 0, signed.stderr
            source = (folder / 'permissions.xml') if name == 'permissions' else governance
            assert signed.stdout.replace('\r\n', '\n') == source.read_text()
        root = ET.fromstring((folder / 'permissions.xml').read_text())
        _check_order(root)
        grant = root.find('permissions/grant')
        assert grant.find('subject_name').text == 'CN=/lifespan/%s' % enclave
        assert grant.find('default').text == 'DENY'
        assert (folder / 'key.pem').stat().st_mode & 0o077 == 0
    # a certificate from another CA is refused by this one
    other = store.parent / 'other'
    keystore.create(other, 42, nodes=['learner_node'])
    assert _openssl('verify', '-CAfile', str(ca), str(
        other / 'enclaves' / 'lifespan' / 'learner_node' / 'cert.pem')).returncode != 0


def _who(store, topic, side):
    """Return the enclaves whose permissions allow ``side`` (publish/subscribe) of ``topic``."""
    found = set()
    for enclave in keystore.GRAPH:
        root = ET.fromstring((store / 'enclaves' / 'lifespan' / enclave /
                              'permissions.xml').read_text())
        if topic in {t.text for t in root.iterfind('.//allow_rule/%s/topics/topic' % side)}:
            found.add(enclave)
    return found


def test_the_permissions_name_exactly_the_graphs_clients(store):
    clients = {'learner_node', 'policy_node', 'trial_runner'}
    for service in ('reset', 'step', 'estimate_rul'):
        assert _who(store, 'rq/lab/%sRequest' % service, 'publish') == clients
    assert _who(store, 'rq/lab/stepRequest', 'subscribe') == {'hardware_node'}
    assert _who(store, 'rq/lab/estimate_rulRequest', 'subscribe') == {'fea_node'}
    ledger = 'rq/lab/fea_node/record_executionRequest'
    assert _who(store, ledger, 'publish') == {'trial_runner'}
    assert _who(store, ledger, 'subscribe') == {'fea_node'}
    assert _who(store, 'rq/lab/hardware_node/clear_faultRequest', 'publish') == \
        {'trial_runner'}
    # the orchestrator's participant may discover, nothing more
    pub, sub = keystore.dds_topics(keystore.BRINGUP, keystore.GRAPH[keystore.BRINGUP], 'lab')
    assert not [t for t in pub + sub if t.startswith('rq/') and 'lifespan_bringup' not in t]


def test_the_keystore_command_refuses_bad_arguments(tmp_path):
    for args, match in ((['--domain-id', '400'], 'domain id must be in'),
                        (['--domain-id', '1', '--days', '0'], 'days must be in')):
        done = subprocess.run(BRINGUP[:2] + ['lifespan-keystore', 'create', str(tmp_path)]
                              + args, capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and match in done.stderr
        assert 'Traceback' not in done.stderr


def test_a_secured_graph_gets_one_enclave_per_process(monkeypatch, tmp_path):
    monkeypatch.setenv('ROS_SECURITY_ENABLE', 'true')
    assert orchestrator._enclave_args('hardware_node') == [
        '--ros-args', '--enclave', '/lifespan/hardware_node']
    config = graph_config.from_mapping({'graph': 'g', 'nodes': {'sim_node': {}}})
    lines = []
    graph = orchestrator.Graph(config, {'sim_node': {}}, log=lines.append)
    assert graph.run() == orchestrator.EXIT_CONFIG
    assert any('--mode processes' in line for line in lines)


@pytest.mark.skipif(os.environ.get('LIFESPAN_STOCK_JAZZY') != '1',
                    reason='needs a stock Jazzy install with DDS security (set '
                    'LIFESPAN_STOCK_JAZZY=1 there); the PyPI wheels have none')
def test_an_outside_participant_without_the_keystore_cannot_call_step(store, tmp_path):
    config = tmp_path / 'hw.yaml'
    config.write_text('graph: hw\nmode: processes\nnamespace: lab\ndomain_id: 42\n'
                      'discovery_range: SUBNET\nnodes:\n  hardware_node: {fake_robot: true}\n')
    env = dict(os.environ, ROS_SECURITY_KEYSTORE=str(store), ROS_SECURITY_ENABLE='true',
               ROS_SECURITY_STRATEGY='Enforce', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    graph = subprocess.Popen(BRINGUP + [str(config)], env=env)
    try:
        time.sleep(20)
        context = Context()
        rclpy.init(context=context, domain_id=42)     # no keystore: not authenticated
        try:
            from lifespan_interfaces.srv import StepEpisode
            node = Node('intruder', context=context)
            client = node.create_client(StepEpisode, '/lab/step')
            assert not client.wait_for_service(timeout_sec=10.0)
        finally:
            rclpy.try_shutdown(context=context)
    finally:
        _stop(graph)
