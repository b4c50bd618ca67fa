"""
``lifespan-bringup CONFIG.yaml``: start a graph of nodes from a YAML config.

``ros2 launch`` is not available in this environment; this is how the graph is started.
The config names the nodes (``sim_node`` or ``hardware_node``, ``fea_node``, and
``learner_node`` or ``policy_node``) and their parameters (see
:mod:`lifespan_bringup_py.graph_config`). The parameters are checked against the nodes'
declarations before anything starts; then the servers start, the worker once their
services are up, and the command exits with the worker (0), on SIGINT/SIGTERM (0, all
nodes stopped within 5 s), when a node dies (1, naming it) or on a bad config (2).

Every graph keeps DDS discovery on the host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``)
unless its config names a wider ``discovery_range``, and runs on a DDS domain of its own:
``--domain-id`` (or the config's ``domain_id``), else the first id that no other of the
project's graphs on this host holds. The parameter check runs on that domain too.

Shipped configs (``share/lifespan_bringup_py/config``, ``--list`` prints them):
``train_object_moving``, ``train_door_opening``, ``evaluate`` (a checkpoint's executions
in the sim with their RULs), ``deploy_policy`` (a checkpoint on the UR5e through
hardware_node), ``hardware_trial`` (hardware_node and fea_node's ledger, serving
``lifespan-trial``) and ``serve_sim``. A bare name is looked up among them.

Examples::

    lifespan-bringup train_object_moving --set learner_node.out_dir=out/ours_s0
    lifespan-bringup evaluate --mode processes \
        --set policy_node.checkpoint=out/ours_s0/checkpoint.zip
    lifespan-bringup my_graph.yaml --check        # check and print the graph, start nothing
"""

import argparse
import pathlib
import signal
import sys

from lifespan_bringup_py import graph_config
from lifespan_bringup_py.graph_config import ConfigError, MODES
from lifespan_tools.cli import command


def shipped_configs() -> pathlib.Path:
    """Return the shipped config folder: the installed one, else the source tree's."""
    here = pathlib.Path(__file__).resolve()
    # <prefix>/lib/pythonX.Y/site-packages/lifespan_bringup_py/bringup.py
    installed = here.parents[4] / 'share' / 'lifespan_bringup_py' / 'config'
    return installed if installed.is_dir() else here.parents[1] / 'config'


def resolve(name: str) -> pathlib.Path:
    """Return the config file ``name``: a path, or the name of a shipped config."""
    path = pathlib.Path(name)
    if path.is_file() or path.suffix in ('.yaml', '.yml') or '/' in name:
        return path
    shipped = shipped_configs() / ('%s.yaml' % name)
    if not shipped.is_file():
        known = sorted(p.stem for p in shipped_configs().glob('*.yaml'))
        raise ConfigError('no config %r: not a file, nor a shipped config (%s)' % (
            name, ', '.join(known)))
    return shipped


@command('lifespan-bringup')
def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(
        description=__doc__.strip().splitlines()[0].replace('``', ''),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='exit codes: 0 done or stopped, 1 a node died, 2 a bad config')
    parser.add_argument('config', nargs='?', help='a graph YAML file or a shipped name')
    parser.add_argument('--mode', choices=MODES, help="replaces the config's mode")
    parser.add_argument('--namespace', help="replaces the config's namespace")
    parser.add_argument('--domain-id', metavar='ID|auto',
                        help="replaces the config's DDS domain id (auto: a free one)")
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='set a parameter (VALUE read as YAML); repeatable')
    parser.add_argument('--check', action='store_true',
                        help='check the config and print the graph; start nothing')
    parser.add_argument('--list', action='store_true', help='list the shipped configs')
    args = parser.parse_args(argv)
    if args.list:
        for path in sorted(shipped_configs().glob('*.yaml')):
            print('%-22s %s' % (path.stem, path))
        return 0
    if not args.config:
        parser.error('give a config (a YAML file or one of --list)')
    from lifespan_bringup_py import orchestrator
    from lifespan_tools import discovery
    try:
        config = graph_config.load(resolve(args.config), args.set, args.mode, args.namespace,
                                   args.domain_id)
        lease = discovery.DomainLease.claim(config.domain_id)
    except (ConfigError, discovery.DiscoveryError) as exc:
        print('lifespan-bringup: %s' % exc, file=sys.stderr)
        return orchestrator.EXIT_CONFIG
    with lease, discovery.scoped_environ(orchestrator.graph_environment(config,
                                                                        lease.domain_id)):
        try:
            parameters = orchestrator.check_parameters(config)
            if config.mode == 'processes':
                for kind in config.nodes:
                    orchestrator.executable(kind)   # installed, or a clear error now
        except ConfigError as exc:
            print('lifespan-bringup: %s' % exc, file=sys.stderr)
            return orchestrator.EXIT_CONFIG
        if args.check:
            print('graph %s (%s, namespace %r, domain %d, discovery %s): servers %s, worker '
                  '%s' % (config.name, config.mode, config.namespace or '/', lease.domain_id,
                          config.discovery_range, ', '.join(config.servers),
                          config.worker or 'none'))
            for kind, params in parameters.items():
                print('  %s: %s' % (kind, ', '.join('%s=%r' % kv for kv in params.items())
                                    or 'defaults'))
            return 0
        if config.mode == 'one_process' and config.worker:
            import torch
            torch.set_num_threads(1)        # one core per graph, as the nodes run alone
        graph = orchestrator.Graph(config, parameters, lease=lease)
        signal.signal(signal.SIGINT, graph.request_stop)
        signal.signal(signal.SIGTERM, graph.request_stop)
        return graph.run()


if __name__ == '__main__':
    sys.exit(main())
