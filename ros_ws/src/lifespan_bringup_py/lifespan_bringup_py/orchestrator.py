"""
Start a graph of nodes from a :class:`~lifespan_bringup_py.graph_config.GraphConfig`.

Two modes, one behaviour:

- ``one_process``: every node is built in this process and spun by one executor
  (composition); the worker's job (``learner_node.train``, ``policy_node.execute``) runs
  in its own thread. The executor is a SingleThreadedExecutor, or a MultiThreadedExecutor
  when a node's callbacks block for a whole robot move (``hardware_node``,
  :func:`executor_for`).
- ``processes``: every node is its installed executable (``ros2 run`` finds the same ones)
  started with ``--ros-args --params-file`` and the namespace remap; the worker is the
  last process.

Either way the servers (robot node, fea_node) start first, the worker only once their
services answer discovery, and the graph ends when the worker is done (a graph without a
worker serves until it is stopped). SIGINT and SIGTERM stop it: the worker is told first
(its pending calls end at once), then the servers, within :data:`STOP_S` seconds, after
which anything left is killed and named. A node that dies, exits early or fails is named
with its exit code, the rest are stopped, and :meth:`Graph.run` returns non-zero.

Every graph runs on the host: its contexts and processes start with the config's
discovery range (``LOCALHOST`` unless the config names a wider one), no static peers
unless named, and a DDS domain of its own, claimed on the host for the graph's life
(:class:`~lifespan_tools.discovery.DomainLease`), so two graphs started at once never
see each other's services (:attr:`Graph.environment`).

Before anything starts, the parameters are checked against the nodes' own declarations:
each kind is built once with its defaults in a private context, and every configured name,
type and range is compared with what it declared (:func:`check_parameters`).
"""

import ctypes
import importlib
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Callable, Dict, List

from lifespan_bringup_py import keystore
from lifespan_bringup_py.graph_config import ConfigError, GraphConfig, KINDS
from lifespan_tools import discovery
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.logging import get_logger_effective_level, LoggingSeverity, set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
import yaml

#: the whole stop, from the request to the last node gone (s)
STOP_S = 5.0
#: defaults that keep the check's throw-away instances cheap
_CHECK_OVERRIDES = {'fea_node': {'precompute_builtin': False}}
_TYPE_NAMES = {Parameter.Type.BOOL: 'a bool', Parameter.Type.INTEGER: 'an integer',
               Parameter.Type.DOUBLE: 'a number', Parameter.Type.STRING: 'a string',
               Parameter.Type.STRING_ARRAY: 'a list of strings',
               Parameter.Type.DOUBLE_ARRAY: 'a list of numbers',
               Parameter.Type.INTEGER_ARRAY: 'a list of integers',
               Parameter.Type.BOOL_ARRAY: 'a list of bools'}
EXIT_OK, EXIT_DIED, EXIT_CONFIG = 0, 1, 2


def executor_for(config: GraphConfig, context: Context):
    """
    Return the one-process graph's executor: one thread unless a node's callbacks block.

    A sim graph's calls are lockstep (the worker waits for each reply), so one thread
    serves them all and saves the hand-off to a pool thread per callback (a few percent
    of a training graph's steps/s, measured in the ``lifespan_policy`` README). A node
    that holds its callback for a whole move
    (:attr:`~lifespan_bringup_py.graph_config.NodeKind.blocks`) gets a pool, so that
    parameter and other services are answered during the move.
    """
    if any(KINDS[kind].blocks for kind in config.nodes):
        return MultiThreadedExecutor(context=context)
    return SingleThreadedExecutor(context=context)


class NodeDied(RuntimeError):
    """A node of the graph died, exited early or failed; the message names it."""


def node_class(kind: str):
    """Return the node class of ``kind`` (imported on demand)."""
    module, _, name = KINDS[kind].target.partition(':')
    return getattr(importlib.import_module(module), name)


def declared_parameters(kinds) -> Dict[str, Dict[str, tuple]]:
    """
    Return, per kind, ``{name: (type, descriptor)}`` of the parameters it declares.

    Each kind is built once with its defaults in a private context (its start-up log
    silenced), then destroyed.
    """
    context = Context()
    rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO)
    schemas = {}
    try:
        for kind in kinds:
            level = get_logger_effective_level(kind)
            set_logger_level(kind, LoggingSeverity.FATAL)
            node = None
            try:
                overrides = [Parameter(n, value=v)
                             for n, v in _CHECK_OVERRIDES.get(kind, {}).items()]
                node = node_class(kind)(context=context, parameter_overrides=overrides)
                names = sorted(node.list_parameters([], 0).names)
                schemas[kind] = {
                    n: (node.get_parameter(n).type_, d)
                    for n, d in zip(names, node.describe_parameters(names))}
            finally:
                if node is not None:
                    node.destroy_node()
                set_logger_level(kind, level)
    finally:
        rclpy.try_shutdown(context=context)
    return schemas


def _coerce(where: str, value, type_, descriptor):
    """Return ``value`` as the declared type; ConfigError naming ``where`` otherwise."""
    T = Parameter.Type
    if type_ == T.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type_ == T.DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        value = [float(v) for v in value]
    try:
        given = T.from_parameter_value(value)
    except TypeError:
        given = None
    if given != type_:
        raise ConfigError('%s must be %s, got %r' % (where, _TYPE_NAMES.get(type_, type_),
                                                     value))
    for r in descriptor.floating_point_range:
        if not r.from_value <= value <= r.to_value:
            raise ConfigError('%s must be in [%g, %g], got %r' % (
                where, r.from_value, r.to_value, value))
    for r in descriptor.integer_range:
        if not r.from_value <= value <= r.to_value:
            raise ConfigError('%s must be in [%d, %d], got %r' % (
                where, r.from_value, r.to_value, value))
    return value


def check_parameters(config: GraphConfig, schemas=None) -> Dict[str, dict]:
    """
    Return every node's parameters checked against its declarations, typed as declared.

    ConfigError for a name the node does not declare (with the names it does), a value of
    the wrong type (an integer is taken for a number) or out of the declared range, and a
    policy_node without a checkpoint.
    """
    schemas = schemas or declared_parameters(config.nodes)
    checked = {}
    for kind in config.nodes:
        declared = schemas[kind]
        params = config.parameters(kind, declared)
        for name in params:
            if name not in declared:
                raise ConfigError('%s: nodes.%s.%s: %s has no parameter %r (its '
                                  'parameters: %s)' % (config.source, kind, name, kind, name,
                                                       ', '.join(declared)))
        checked[kind] = {name: _coerce('%s: nodes.%s.%s' % (config.source, kind, name),
                                       value, *declared[name])
                         for name, value in params.items()}
    if 'policy_node' in checked and not checked['policy_node'].get('checkpoint'):
        raise ConfigError('%s: policy_node needs a checkpoint (--set '
                          'policy_node.checkpoint=PATH/checkpoint.zip)' % config.source)
    return checked


def _ready(node: Node, services, timeout_s: float, alive: Callable[[], None]) -> None:
    """
    Wait until every service is in the ROS graph; ``alive()`` raises NodeDied meanwhile.

    The check only discovers (no client is made), so under DDS security the
    orchestrator's enclave needs no right to call the graph's services.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        alive()
        offered = {name for name, _ in node.get_service_names_and_types()}
        missing = [s for s in services if s not in offered]
        if not missing:
            return
        if time.monotonic() >= deadline:
            raise NodeDied('no service %s after %g s' % (', '.join(missing), timeout_s))
        time.sleep(0.05)


class Graph:
    """
    A graph to run once: :meth:`run` starts it, supervises it and stops it.

    :param config: the checked config.
    :param parameters: :func:`check_parameters` of it.
    :param log: where the orchestrator's own lines go.
    :param lease: the graph's domain, claimed by the caller (None: :meth:`run` claims the
        config's ``domain_id``, or a free one, and gives it back at the end).
    """

    def __init__(self, config: GraphConfig, parameters: Dict[str, dict], log=None,
                 lease: 'discovery.DomainLease' = None):
        self.config = config
        self.parameters = parameters
        self.lease = lease
        self.environment: Dict[str, str] = {}
        self.log = log or (lambda line: print('[lifespan-bringup] %s' % line,
                                              file=sys.stderr, flush=True))
        self.stop_requested = threading.Event()
        self.started = threading.Event()

    def request_stop(self, *_):
        """Ask the graph to stop (the signal handlers call this)."""
        self.stop_requested.set()

    def run(self) -> int:
        """Start, supervise until done or stopped, stop; return the exit code."""
        if discovery.security_enabled(os.environ) and self.config.mode == 'one_process':
            self.log('%s: DDS security is enabled (ROS_SECURITY_ENABLE=true): a secured graph '
                     'runs with --mode processes, one enclave per node' % self.config.name)
            return EXIT_CONFIG
        own = self.lease is None
        try:
            lease = self.lease or discovery.DomainLease.claim(self.config.domain_id)
        except discovery.DiscoveryError as exc:
            self.log('%s: %s' % (self.config.name, exc))
            return EXIT_CONFIG
        self.environment = graph_environment(self.config, lease.domain_id)
        self.log('%s: DDS domain %d, discovery %s%s' % (
            self.config.name, lease.domain_id, self.config.discovery_range,
            ', static peers %s' % ', '.join(self.config.static_peers)
            if self.config.static_peers else ''))
        try:
            with discovery.scoped_environ(self.environment):
                parts = self._one_process() if self.config.mode == 'one_process' \
                    else self._processes()
                return self._supervise(*parts)
        finally:
            if own:
                lease.release()

    def _supervise(self, start, alive, finished, stop) -> int:
        """
        Run one graph's life: the same in both modes.

        :param start: starts the nodes (servers, readiness, the worker).
        :param alive: raises NodeDied if a node died.
        :param finished: returns True once the worker is done; raises NodeDied if it failed.
        :param stop: stops everything within :data:`STOP_S`; returns False if something had
            to be killed.
        """
        name, rc = self.config.name, EXIT_OK
        try:
            start()
            self.started.set()
            while not self.stop_requested.is_set():
                alive()
                if finished():
                    self.log('%s: %s done' % (name, self.config.worker))
                    break
                time.sleep(0.05)
            else:
                self.log('%s: stopping on request' % name)
        except NodeDied as exc:
            self.log('%s: %s' % (name, exc))
            rc = EXIT_DIED
        except _Stopped:
            self.log('%s: stopping on request' % name)
        finally:
            if not stop():
                rc = rc or EXIT_DIED
        return rc

    def _or_stop(self, alive):
        def check():
            alive()
            if self.stop_requested.is_set():
                raise _Stopped()
        return check

    # -- one process, one executor ----------------------------------------------------

    def _one_process(self):
        graph = _OneProcess(self)
        return graph.start, graph.alive, graph.finished, graph.stop

    @staticmethod
    def _spin(executor, errors) -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass
        except BaseException as exc:    # noqa: B902 - reported as the graph's death
            errors.append(exc)

    def _work(self, node, result) -> None:
        try:
            getattr(node, KINDS[self.config.worker].work)()
        except Exception as exc:    # noqa: B902 - reported by the supervisor
            if node.context.ok():
                result['error'] = '%s: %s' % (type(exc).__name__, exc)

    # -- one process per node ---------------------------------------------------------

    def _processes(self):
        config = self.config
        self.procs = procs = {}
        folder = tempfile.TemporaryDirectory(prefix='lifespan-bringup-')
        context = Context()
        rclpy.init(context=context, args=_enclave_args(keystore.BRINGUP),
                   signal_handler_options=SignalHandlerOptions.NO,
                   domain_id=int(self.environment[discovery.DOMAIN_VAR]))
        helper = Node('lifespan_bringup', context=context, namespace=config.namespace or None)

        def alive():
            for kind, proc in procs.items():
                code = proc.poll()
                if code is not None and kind != config.worker:
                    raise NodeDied('%s (pid %d) exited with code %d%s' % (
                        kind, proc.pid, code, ' (killed by signal %d)' % -code
                        if code < 0 else ''))

        def start():
            for kind in config.servers:
                procs[kind] = self._spawn(kind, pathlib.Path(folder.name))
            _ready(helper, config.services(), config.ready_timeout_s, self._or_stop(alive))
            self.log('%s: %s ready (%s)' % (config.name, ', '.join(config.servers), ', '.join(
                '%s pid %d' % (k, p.pid) for k, p in procs.items())))
            if config.worker:
                procs[config.worker] = self._spawn(config.worker, pathlib.Path(folder.name))

        def finished():
            proc = procs.get(config.worker)
            if proc is None or proc.poll() is None:
                return False
            if proc.returncode != 0:
                raise NodeDied('%s (pid %d) exited with code %d' % (
                    config.worker, proc.pid, proc.returncode))
            return True

        def stop():
            # The worker first (it calls the servers), then the servers.
            order = [k for k in (config.worker,) if k in procs] + \
                [k for k in reversed(config.servers) if k in procs]
            deadline, clean = time.monotonic() + STOP_S - 0.5, True
            for kind in order:
                if procs[kind].poll() is None:
                    procs[kind].send_signal(signal.SIGINT)
            for kind in order:
                try:
                    procs[kind].wait(timeout=max(deadline - time.monotonic(), 0.05))
                except subprocess.TimeoutExpired:
                    procs[kind].kill()
                    procs[kind].wait()
                    self.log('%s did not stop within %.1f s: killed' % (kind, STOP_S))
                    clean = False
            helper.destroy_node()
            rclpy.try_shutdown(context=context)
            folder.cleanup()
            return clean
        return start, alive, finished, stop

    def _spawn(self, kind: str, folder: pathlib.Path) -> subprocess.Popen:
        params_file = folder / ('%s.yaml' % kind)
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(
            self.parameters[kind])}}))
        cmd = [executable(kind)] + (_enclave_args(kind) or ['--ros-args']) + [
            '--params-file', str(params_file)]
        if self.config.namespace:
            cmd += ['-r', '__ns:=/%s' % self.config.namespace.strip('/')]
        # Its own session: a terminal's Ctrl-C reaches the orchestrator only, which then
        # stops the nodes in order; the parent-death signal stops them if it is killed.
        return subprocess.Popen(cmd, start_new_session=True, preexec_fn=_die_with_parent,
                                env=dict(os.environ, **self.environment))


def _enclave_args(kind: str) -> List[str]:
    """Return ``--ros-args --enclave /lifespan/<kind>`` under DDS security, else []."""
    if not discovery.security_enabled(os.environ):
        return []
    return ['--ros-args', '--enclave', keystore.enclave_of(kind)]


def graph_environment(config: GraphConfig, domain_id: int) -> Dict[str, str]:
    """Return the variables every context and process of ``config``'s graph starts with."""
    return discovery.graph_environment(config.discovery_range, config.static_peers,
                                       domain_id)


class _Stopped(Exception):
    """A stop was requested while the graph was starting."""


def executable(kind: str) -> str:
    """Return the installed executable of ``kind`` (``lib/<package>/<name>``)."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    k = KINDS[kind]
    try:
        prefix = get_package_prefix(k.package)
    except PackageNotFoundError as exc:
        raise ConfigError('package %s is not installed (source install/setup.bash, or '
                          'make setup)' % k.package) from exc
    path = pathlib.Path(prefix) / 'lib' / k.package / k.executable
    if not os.access(path, os.X_OK):
        raise ConfigError('no executable %s' % path)
    return str(path)


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the orchestrator dies (Linux prctl)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class _OneProcess:
    """The nodes of a one-process graph in one context and executor: start, watch, stop."""

    def __init__(self, graph: 'Graph'):
        self.graph, self.config = graph, graph.config
        self.context = context = Context()
        rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO,
                   domain_id=int(graph.environment[discovery.DOMAIN_VAR]))
        self.executor = executor_for(self.config, context)
        graph.nodes = self.nodes = {}
        self.spin_error: List[BaseException] = []
        self.worker: Dict[str, object] = {}
        self.helper = Node('lifespan_bringup', context=context,
                           namespace=self.config.namespace or None)
        self.spinner = threading.Thread(target=graph._spin,
                                        args=(self.executor, self.spin_error), daemon=True)

    def alive(self) -> None:
        """Raise NodeDied if the executor stopped or a node left the graph."""
        if self.spin_error:
            raise NodeDied('the executor stopped: %r' % self.spin_error[0])
        present = set(self.executor.get_nodes())
        for kind, node in self.nodes.items():
            try:
                with node.handle:       # InvalidHandle once the node is destroyed
                    pass
            except InvalidHandle:
                present.discard(node)
            if node not in present:
                raise NodeDied('%s is gone from the graph (destroyed)' % kind)

    def build(self, kind: str) -> None:
        """Build the node ``kind`` with its parameters and add it to the executor."""
        params = [Parameter(n, value=v) for n, v in self.graph.parameters[kind].items()]
        try:
            node = node_class(kind)(context=self.context,
                                    namespace=self.config.namespace or None,
                                    parameter_overrides=params)
        except Exception as exc:    # noqa: B902 - a node refusing its parameters
            raise NodeDied('%s did not start: %s' % (kind, exc)) from exc
        self.nodes[kind] = node
        self.executor.add_node(node)

    def start(self) -> None:
        """Start the servers, wait until they answer, then start the worker."""
        config = self.config
        for kind in config.servers:
            self.build(kind)
        self.spinner.start()
        # The helper is not spun (its readiness check reads the ROS graph, as in
        # processes mode): its parameter services would only add to the executor's
        # wait set at every call of the run.
        _ready(self.helper, config.services(), config.ready_timeout_s,
               self.graph._or_stop(self.alive))
        self.graph.log('%s: %s ready (one process)' % (config.name, ', '.join(config.servers)))
        if config.worker:
            self.build(config.worker)
            self.worker['thread'] = threading.Thread(
                target=self.graph._work, args=(self.nodes[config.worker], self.worker),
                daemon=True)
            self.worker['thread'].start()

    def finished(self) -> bool:
        """Return True once the worker is done; NodeDied if it failed."""
        thread = self.worker.get('thread')
        if thread is None or thread.is_alive():
            return False
        if 'error' in self.worker:
            raise NodeDied('%s failed: %s' % (self.config.worker, self.worker['error']))
        return True

    def stop(self) -> bool:
        """Stop the worker, the executor and every node; False if the worker lingered."""
        self.context.try_shutdown()      # pending calls end at once; the worker returns
        thread = self.worker.get('thread')
        if thread is not None:
            thread.join(timeout=max(STOP_S - 1.5, 0.5))
        self.executor.shutdown(timeout_sec=1.0)
        if self.spinner.is_alive():
            self.spinner.join(timeout=1.0)
        for node in list(self.nodes.values()) + [self.helper]:
            try:
                node.destroy_node()
            except Exception as exc:  # noqa: B902 - the rest must still go
                self.graph.log('destroying %s: %s' % (node.get_name(), exc))
        if thread is not None and thread.is_alive():
            self.graph.log('%s did not stop within %.1f s' % (self.config.worker, STOP_S))
            return False
        return True
