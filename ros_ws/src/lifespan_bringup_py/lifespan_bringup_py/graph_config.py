"""
The graph config of ``lifespan-bringup``: which nodes to start, with which parameters.

A config is a YAML mapping (see ``config/*.yaml``)::

    graph: train_object_moving      # a name, for the messages
    mode: one_process               # one_process (one executor) | processes
    namespace: ''                   # every node's namespace: isolates graphs on one host
    task: object_moving             # given to every node that has a `task` parameter
    tool: tool1                     # likewise `tool` (fea_node: its default tool)
    ready_timeout_s: 120            # how long to wait for the servers' services
    discovery_range: LOCALHOST      # where DDS discovery reaches (LOCALHOST unless named)
    domain_id: auto                 # auto: a domain no other of the project's graphs holds
    nodes:                          # node kind -> its parameters
      sim_node: {physics_hz: 240.0}
      fea_node: {}
      learner_node: {method: ours, timesteps: 15000, out_dir: out/train}

This module has no rclpy: it reads and checks the file's shape and the graph's roles. The
parameters themselves are checked against the nodes' own declarations (names, types,
ranges) by :mod:`lifespan_bringup_py.orchestrator` before anything starts.
"""

import dataclasses
import pathlib
from typing import Dict, Optional, Tuple

from lifespan_tools import discovery
from lifespan_tools.yaml_io import yaml_problem
import yaml

MODES = ('one_process', 'processes')


@dataclasses.dataclass(frozen=True)
class NodeKind:
    """
    One node the orchestrator can start.

    :param package: its ROS package (``ros2 run PACKAGE EXECUTABLE``).
    :param executable: its executable, also the node's name.
    :param target: ``module:Class`` of the node (one-process mode).
    :param role: ``robot`` (serves reset/step), ``fea`` (serves estimate_rul) or
        ``worker`` (a client that does its job and exits).
    :param services: the services it serves, relative to its namespace (readiness).
    :param work: a worker's method that does its job (one-process mode).
    :param blocks: its callbacks hold the executor for a whole robot move (a real arm's
        move takes a control period or more); a one-process graph with such a node spins
        a MultiThreadedExecutor so that the other callbacks are served meanwhile.
    """

    package: str
    executable: str
    target: str
    role: str
    services: Tuple[str, ...] = ()
    work: str = ''
    blocks: bool = False


KINDS: Dict[str, NodeKind] = {k.executable: k for k in (
    NodeKind('lifespan_sim', 'sim_node', 'lifespan_sim.sim_node:SimNode', 'robot',
             ('reset', 'step')),
    NodeKind('lifespan_sim', 'hardware_node', 'lifespan_sim.hardware_node:HardwareNode',
             'robot', ('reset', 'step'), blocks=True),
    NodeKind('lifespan_fea', 'fea_node', 'lifespan_fea.fea_node:FeaNode', 'fea',
             ('estimate_rul',)),
    NodeKind('lifespan_policy', 'learner_node', 'lifespan_policy.learner_node:LearnerNode',
             'worker', work='train'),
    NodeKind('lifespan_policy', 'policy_node', 'lifespan_policy.policy_node:PolicyNode',
             'worker', work='execute'),
)}

#: parameters that name a file that must exist before the graph starts
FILE_PARAMETERS = ('checkpoint', 'envelope_file', 'calibration_file', 'materials_file')
#: parameters given to every node that declares them, from the config's top level
SHARED = ('task', 'tool')
_TOP = {'graph', 'mode', 'namespace', 'task', 'tool', 'ready_timeout_s', 'nodes',
        'discovery_range', 'static_peers', 'domain_id'}


class ConfigError(ValueError):
    """A graph config that cannot be started; the message says where and why."""


@dataclasses.dataclass(frozen=True)
class GraphConfig:
    """
    A checked graph config.

    :param name: the graph's name.
    :param nodes: node kind -> its parameters, as written.
    :param shared: ``task`` / ``tool`` for every node that declares them and does not set
        them itself (:meth:`parameters`).
    :param mode: ``one_process`` or ``processes``.
    :param namespace: the nodes' namespace ('' = the root).
    :param ready_timeout_s: how long to wait for the servers' services (s).
    :param source: the file it came from, for messages.
    :param discovery_range: where DDS discovery reaches
        (:data:`lifespan_tools.discovery.RANGES`); the host unless a config names more.
    :param static_peers: hosts discovered beyond the range (none by default).
    :param domain_id: the graph's DDS domain, or None: one no other of the project's
        graphs on the host holds (:class:`lifespan_tools.discovery.DomainLease`).
    """

    name: str
    nodes: Dict[str, dict]
    shared: Dict[str, object] = dataclasses.field(default_factory=dict)
    mode: str = 'one_process'
    namespace: str = ''
    ready_timeout_s: float = 120.0
    source: str = '<config>'
    discovery_range: str = discovery.DEFAULT_RANGE
    static_peers: Tuple[str, ...] = ()
    domain_id: Optional[int] = None

    def __post_init__(self):
        where = self.source
        try:
            object.__setattr__(self, 'discovery_range',
                               discovery.check_range(self.discovery_range))
            if self.domain_id is not None:
                discovery.check_domain_id(self.domain_id)
        except discovery.DiscoveryError as exc:
            raise ConfigError('%s: %s' % (where, exc)) from exc
        if isinstance(self.static_peers, str) or not all(
                isinstance(p, str) and p.strip() for p in self.static_peers):
            raise ConfigError('%s: static_peers must be a list of host names or addresses, '
                              'got %r' % (where, self.static_peers))
        if not self.name or not isinstance(self.name, str):
            raise ConfigError('%s: graph must be a non-empty name' % where)
        if self.mode not in MODES:
            raise ConfigError('%s: mode must be one of %s, got %r' % (where, MODES, self.mode))
        if not isinstance(self.namespace, str) or (
                self.namespace and not _valid_namespace(self.namespace)):
            raise ConfigError('%s: namespace %r is not a ROS namespace (letters, digits, _ '
                              'and /, not starting with a digit)' % (where, self.namespace))
        if not (isinstance(self.ready_timeout_s, (int, float))
                and 0.0 < float(self.ready_timeout_s) <= 3600.0):
            raise ConfigError('%s: ready_timeout_s must be in (0, 3600] s, got %r'
                              % (where, self.ready_timeout_s))
        if not isinstance(self.nodes, dict) or not self.nodes:
            raise ConfigError('%s: nodes must map node kinds to their parameters' % where)
        for kind, params in self.nodes.items():
            if kind not in KINDS:
                raise ConfigError('%s: unknown node %r (known: %s)' % (
                    where, kind, ', '.join(sorted(KINDS))))
            if not isinstance(params, dict):
                raise ConfigError('%s: nodes.%s must be a mapping of parameters, got %r'
                                  % (where, kind, params))
        robots = [k for k in self.nodes if KINDS[k].role == 'robot']
        workers = [k for k in self.nodes if KINDS[k].role == 'worker']
        if len(robots) > 1:
            raise ConfigError('%s: one robot node per graph (sim_node or hardware_node), got '
                              '%s' % (where, ' and '.join(robots)))
        if len(workers) > 1:
            raise ConfigError('%s: one worker per graph (learner_node or policy_node), got %s'
                              % (where, ' and '.join(workers)))
        for worker in workers:
            if not robots:
                raise ConfigError('%s: %s needs a robot node (sim_node or hardware_node)'
                                  % (where, worker))
            needs_fea = worker == 'learner_node' or self.nodes[worker].get('estimate_rul',
                                                                           True)
            if needs_fea and 'fea_node' not in self.nodes:
                raise ConfigError('%s: %s needs fea_node for the RUL (policy_node: or '
                                  'estimate_rul: false)' % (where, worker))
        self._check_files_and_tasks()

    def _check_files_and_tasks(self) -> None:
        """Raise ConfigError if a file parameter, a tool file or a task is not there."""
        where = self.source
        for kind, params in self.nodes.items():
            for name in FILE_PARAMETERS:
                value = params.get(name)
                if isinstance(value, str) and value and not pathlib.Path(value).is_file():
                    raise ConfigError('%s: nodes.%s.%s: no file %s' % (where, kind, name,
                                                                       value))
        from lifespan_sim.tasks import task_names
        for kind, params in list(self.nodes.items()) + [('(top level)', self.shared)]:
            tool, task = params.get('tool'), params.get('task')
            if isinstance(tool, str) and tool.endswith(('.yaml', '.yml')) and \
                    not pathlib.Path(tool).is_file():
                raise ConfigError('%s: nodes.%s.tool: no tool file %s' % (where, kind, tool))
            if task is not None and task not in task_names():
                raise ConfigError('%s: nodes.%s.task: %r is not a task (one of %s)'
                                  % (where, kind, task, task_names()))

    def parameters(self, kind: str, declared) -> dict:
        """Return ``kind``'s parameters with the shared ones it ``declared`` filled in."""
        params = dict(self.nodes[kind])
        for key, value in self.shared.items():
            if key in declared:
                params.setdefault(key, value)
        return params

    @property
    def worker(self) -> Optional[str]:
        """Return the worker node's kind, or None for a graph of servers only."""
        return next((k for k in self.nodes if KINDS[k].role == 'worker'), None)

    @property
    def servers(self) -> Tuple[str, ...]:
        """Return the server nodes' kinds (robot first, then fea_node)."""
        order = {'robot': 0, 'fea': 1}
        return tuple(sorted((k for k in self.nodes if KINDS[k].role in order),
                            key=lambda k: order[KINDS[k].role]))

    def services(self) -> Tuple[str, ...]:
        """Return the fully qualified services the servers must offer before the worker."""
        prefix = '/' + self.namespace.strip('/') if self.namespace.strip('/') else ''
        return tuple('%s/%s' % (prefix, s) for k in self.servers for s in KINDS[k].services)


def _valid_namespace(ns: str) -> bool:
    parts = ns.strip('/').split('/')
    return all(p and (p[0].isalpha() or p[0] == '_') and all(c.isalnum() or c == '_'
                                                             for c in p) for p in parts)


def parse_override(text: str) -> Tuple[str, str, object]:
    """
    Parse ``NODE.PARAM=VALUE`` (VALUE read as YAML: numbers, true/false, strings).

    Returns ``(node, param, value)``; ConfigError if malformed.
    """
    key, sep, value = text.partition('=')
    node, dot, param = key.partition('.')
    if not sep or not dot or not node or not param:
        raise ConfigError('--set wants NODE.PARAM=VALUE, got %r' % text)
    try:
        parsed = yaml.safe_load(value) if value.strip() else ''
    except yaml.YAMLError as exc:
        raise ConfigError('--set %s: %s' % (text, exc)) from exc
    return node, param, parsed


def load(path, overrides=(), mode: Optional[str] = None,
         namespace: Optional[str] = None, domain_id=None) -> GraphConfig:
    """
    Read and check a graph config file.

    :param overrides: ``NODE.PARAM=VALUE`` strings applied after the file (``--set``).
    :param mode: replaces the file's mode if given (``--mode``).
    :param namespace: replaces the file's namespace if given (``--namespace``).
    :param domain_id: replaces the file's domain id if given (``--domain-id``: an id or
        ``auto``).
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise ConfigError('no config file %s' % path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError('%s: %s' % (path, yaml_problem(exc))) from exc
    return from_mapping(data, str(path), overrides, mode, namespace, domain_id)


def _domain(value, source):
    """Return a config's ``domain_id`` (``auto``, absent or None: None)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == 'auto'):
        return None
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value)
    try:
        return discovery.check_domain_id(value)
    except discovery.DiscoveryError as exc:
        raise ConfigError('%s: %s' % (source, exc)) from exc


def from_mapping(data, source: str = '<config>', overrides=(), mode: Optional[str] = None,
                 namespace: Optional[str] = None, domain_id=None) -> GraphConfig:
    """Check a config given as a mapping (see :func:`load`)."""
    if not isinstance(data, dict):
        raise ConfigError('%s: a graph config is a mapping, got %r' % (source,
                                                                       type(data).__name__))
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError('%s: unknown key %s (known: %s)' % (source, ', '.join(unknown),
                                                              ', '.join(sorted(_TOP))))
    nodes = data.get('nodes')
    if not isinstance(nodes, dict):
        raise ConfigError('%s: nodes must map node kinds to their parameters' % source)
    nodes = {kind: dict(params or {}) if isinstance(params, dict) or params is None
             else params for kind, params in nodes.items()}
    for text in overrides:
        kind, param, value = parse_override(text)
        if kind not in nodes:
            raise ConfigError('--set %s: the graph has no node %r (its nodes: %s)' % (
                text, kind, ', '.join(nodes)))
        nodes[kind][param] = value
    peers = data.get('static_peers') or ()
    return GraphConfig(
        name=data.get('graph', ''), nodes=nodes,
        shared={key: data[key] for key in SHARED if key in data},
        mode=mode if mode is not None else data.get('mode', 'one_process'),
        namespace=namespace if namespace is not None else data.get('namespace', ''),
        ready_timeout_s=data.get('ready_timeout_s', 120.0), source=source,
        discovery_range=data.get('discovery_range') or discovery.DEFAULT_RANGE,
        static_peers=tuple(peers) if isinstance(peers, (list, tuple)) else peers,
        domain_id=_domain(domain_id if domain_id is not None else data.get('domain_id'),
                          source))
