"""
``lifespan-trial``: run a trained policy until the tool breaks, counting its executions.

The policy (a ``checkpoint.zip``) runs through the robot node's ``reset`` / ``step``
(``hardware_node``, or ``sim_node`` for a simulated trial), one execution after another,
with the deterministic policy. Every finished execution is appended to the trial log
(``--log``, JSON lines, fsync'ed): a killed or crashed trial resumes with the next
execution when started again with the same log. The tool is judged broken by
``--failures-in-row`` task failures in a row, a wrench signature drop
(``--drop-fraction`` of the first ``--window`` executions' mean peak TCP force, the peak
of the monitoring loop's samples), or the operator (``--ask-operator``: asked on the
terminal after each failed execution). A robot fault (a protective stop, a force
overrun, lost tracking) or a refused start (the object not put back) is logged apart and
is not an execution: the runner waits for the operator, then calls ``--clear-fault``
(hardware_node's ``~/clear_fault``) and goes on. In the
sim, ``--record SERVICE`` (fea_node's ``/fea_node/record_execution``, with its
``ledger_path`` set) adds each execution to the damage ledger, and the log keeps the
predicted executions left beside the count. ``--report LOG [LOG ...]`` prints the
executions-to-failure table of finished trials.
"""

import argparse
import pathlib
import sys

from lifespan_bringup_py.trial import describe, FailureRule, report, run_trial, summary, \
    TrialLog
from lifespan_tools.cli import command


def execution(env, sac, with_history: bool = False):
    """
    Return ``execute()`` for run_trial: one deterministic episode through ``env``.

    A reset refused for a robot fault or an unready scene, and a step failed by a robot
    fault, return an event (not an execution). The peak force is the largest of the steps'
    ``peak_force_n`` (the monitoring loop's samples on the robot).
    """
    import numpy as np
    from lifespan_policy.graph_env import TransportError

    def execute():
        try:
            obs, _ = env.reset()
        except TransportError as exc:
            if exc.robot_fault or exc.start_refused:
                return {'event': 'robot_fault' if exc.robot_fault else 'start_refused',
                        'message': str(exc), 'steps': 0}
            raise
        done, steps, peak = False, 0, 0.0
        while not done:
            obs, _, terminated, truncated, info = env.step(
                sac.predict(obs, deterministic=True)[0])
            steps += 1
            wrench = np.asarray(info.get('ee_wrench', np.zeros(6)), dtype=float)
            peak = max(peak, float(info.get('peak_force_n', np.linalg.norm(wrench[:3]))))
            done = terminated or truncated
        if info.get('robot_fault'):
            fault = {'event': 'robot_fault', 'steps': steps, 'peak_force_n': peak,
                     'message': info.get('transport_error') or info.get('envelope_stop', '')}
            if with_history and 'transport_error' not in info:
                fault['history'] = env.unwrapped.load_history()   # the tool felt it
            return fault
        row = {'success': bool(info.get('task_success', False)), 'steps': steps,
               'peak_force_n': peak}
        if 'transport_error' in info:
            row['error'] = info['transport_error']
        if with_history:
            row['history'] = env.unwrapped.load_history() if 'transport_error' not in info \
                else None
        return row
    return execute


def recorder(client, tool: str, timeout_s: float = 60.0):
    """Return record(history, execution_id) -> ledger figures over ~/record_execution."""
    from lifespan_interfaces.srv import RecordExecution
    from lifespan_tools.guard import call
    from lifespan_tools.messages import set_history

    def record(history, execution_id: int = 0):
        request = RecordExecution.Request(tool=tool, execution_id=int(execution_id))
        set_history(request, 'history', history, nested=False)
        reply = call(client, request, timeout_s)
        if not reply.success:
            return {'ledger_error': reply.message}
        return {'ledger_executions': int(reply.executions), 'episode_rul': reply.episode_rul,
                'accumulated_damage': reply.accumulated_damage,
                'executions_left': reply.executions_left, 'ledger_broken': reply.broken}
    return record


def fault_clearer(client, timeout_s: float = 60.0, ask=input, say=print):
    """
    Return recover(event) for run_trial: the operator, then hardware_node's ~/clear_fault.

    A robot fault: the operator clears the cause on the pendant and confirms; the runner
    calls ``~/clear_fault`` and asks again while it answers that the fault remains. A
    refused start: the operator puts the object back (or shuts the door) and confirms.
    """
    from lifespan_tools.guard import call
    from std_srvs.srv import Trigger

    def recover(event):
        say('%s: %s' % (event['event'], event.get('message', '')))
        if event['event'] == 'start_refused':
            ask('put the object back (or shut the door), then press Enter ')
            return
        while True:
            ask('clear the cause on the pendant (unlock the stop), then press Enter ')
            if client is None:
                return
            reply = call(client, Trigger.Request(), timeout_s)
            say(reply.message)
            if reply.success:
                return
    return recover


def read_log(path: str) -> TrialLog:
    """Return the trial log at ``path`` for a report; ValueError if it is none."""
    if not pathlib.Path(path).is_file():
        raise ValueError('%s: no such trial log' % path)
    log = TrialLog(path)
    if not log.description:
        raise ValueError('%s: not a trial log (no "trial" line)' % path)
    return log


def build_parser() -> argparse.ArgumentParser:
    """Return ``lifespan-trial``'s options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--checkpoint')
    parser.add_argument('--log', help='trial log (JSON lines); resumed if it exists')
    parser.add_argument('--method', default='', help="for the report ('' = the checkpoint's)")
    parser.add_argument('--tool', default='',
                        help='the tool mounted, as the ledger records it (built-in id or tool '
                             "YAML path; '' = the checkpoint's training tool), e.g. "
                             'tool1_notched for a policy trained on tool1')
    parser.add_argument('--record', default='', help="fea_node's record_execution service")
    parser.add_argument('--clear-fault', default='',
                        help="hardware_node's clear_fault service (e.g. "
                             '/hardware_node/clear_fault): called after each robot fault '
                             'once the operator confirms')
    parser.add_argument('--failures-in-row', type=int, default=3)
    parser.add_argument('--drop-fraction', type=float, default=0.5)
    parser.add_argument('--window', type=int, default=5)
    parser.add_argument('--ask-operator', action='store_true')
    parser.add_argument('--unattended', action='store_true',
                        help='nobody clears a robot fault (the sim: its next reset starts '
                             'afresh): faults are logged and the next attempt follows')
    parser.add_argument('--max-executions', type=int, default=10_000)
    parser.add_argument('--timeout-s', type=float, default=60.0)
    parser.add_argument('--report', nargs='+', metavar='LOG', help='print the table, exit')
    parser.add_argument('--materials', default='',
                        help="with --report: the materials file the ledger used (fea_node's "
                             "materials_file), for the a that makes the damage 1; '' = the "
                             "tool file's")
    return parser


def trial_through_graph(node, args, sac, config: dict, rule: FailureRule) -> str:
    """Run the trial of ``args`` through the graph's services from ``node``; its result."""
    from lifespan_interfaces.srv import RecordExecution
    from lifespan_policy.client_node import graph_env
    p = {'task': config.get('task', 'object_moving'),
         'tool': args.tool or config.get('tool', 'tool1'),
         'reset_service': 'reset', 'step_service': 'step', 'rul_service': 'estimate_rul',
         'service_timeout_s': args.timeout_s, 'retries': 2}
    env, transport = graph_env(node, p, estimator=False)
    transport.wait(args.timeout_s, rul=False)
    record = None
    if args.record:
        client = node.create_client(RecordExecution, args.record)
        if not client.wait_for_service(timeout_sec=args.timeout_s):
            raise RuntimeError('no service %s' % args.record)
        record = recorder(client, p['tool'], args.timeout_s)
    log = TrialLog(args.log, describe(task=p['task'], tool=p['tool'],
                                      method=args.method or config.get('method', '?'),
                                      checkpoint=args.checkpoint))
    if log.rows:
        print('resuming after execution %d' % len(log.rows), file=sys.stderr)

    def confirm(question):
        return input(question + ' [y/N] ').strip().lower() in ('y', 'yes')
    clear = None
    if args.clear_fault:
        from std_srvs.srv import Trigger
        clear = node.create_client(Trigger, args.clear_fault)
        if not clear.wait_for_service(timeout_sec=args.timeout_s):
            raise RuntimeError('no service %s' % args.clear_fault)
    recover = None if args.unattended else fault_clearer(
        clear, args.timeout_s, say=lambda line: print(line, file=sys.stderr))
    return run_trial(execution(env, sac, record is not None), log, rule, confirm,
                     record, lambda line: print(line, file=sys.stderr), recover)


@command('lifespan-trial')
def main(argv=None) -> int:
    """Command-line entry (``lifespan-trial``)."""
    parser = build_parser()
    from rclpy.utilities import remove_ros_args     # --ros-args --enclave ... go to rclpy
    ros_argv = sys.argv if argv is None else ['lifespan-trial'] + list(argv)
    args = parser.parse_args(remove_ros_args(ros_argv)[1:])
    if args.report:
        loader = None
        if args.materials:
            from functools import partial
            from lifespan_tools.tool import load_tool
            if not pathlib.Path(args.materials).is_file():
                parser.error('--materials: no such file %s' % args.materials)
            loader = partial(load_tool, materials_file=pathlib.Path(args.materials))
        print(report([summary(read_log(p)) for p in args.report], loader))
        return 0
    if not args.checkpoint or not args.log:
        parser.error('--checkpoint and --log are needed (or --report)')
    try:
        rule = FailureRule(args.failures_in_row, args.drop_fraction, args.window,
                           args.ask_operator, args.max_executions)
    except ValueError as exc:
        parser.error(str(exc))
    import rclpy
    from lifespan_policy import checkpoint
    from lifespan_tools.base_node import spin_in_thread
    from rclpy.node import Node
    try:
        sac, state = checkpoint.load_policy(args.checkpoint)
    except checkpoint.CheckpointError as exc:
        print('lifespan-trial: %s' % exc, file=sys.stderr)
        return 2
    rclpy.init(args=ros_argv)
    node = Node('trial_runner')
    spinner = spin_in_thread(node)
    try:
        result = trial_through_graph(node, args, sac, state.get('config') or {}, rule)
    except (RuntimeError, ValueError, OSError) as exc:
        print('lifespan-trial: %s' % exc, file=sys.stderr)
        return 2
    finally:
        spinner.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
