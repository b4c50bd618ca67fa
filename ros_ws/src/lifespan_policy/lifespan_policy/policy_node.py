"""
policy_node: run a trained policy for N executions through the robot node's services.

It loads a ``lifespan-train`` / ``learner_node`` checkpoint (verified before unpickling),
then runs ``executions`` episodes through the ``reset`` / ``step`` services of ``sim_node``
or ``hardware_node`` with the deterministic policy (or a sampled one), asks ``fea_node``
for each execution's RUL, logs one line per execution and a summary, writes the rows and
the summary (:func:`lifespan_policy.evaluate.summarize`) to ``output`` (JSON, atomically)
and exits. ``task`` and ``tool`` default to the checkpoint's run. Started without a
checkpoint, it says so and idles until shut down.

Calls are made from the main thread while the node spins in its own (as in learner_node):
timeouts are bounded, ``reset`` and ``estimate_rul`` are retried, ``step`` never is.
"""

import json
import math
import pathlib
import sys
import time

from lifespan_policy import checkpoint
from lifespan_policy.client_node import graph_env
from lifespan_policy.evaluate import run_episodes, summarize
from lifespan_policy.graph_env import spaces, TransportError
from lifespan_policy.parameters import policy_node_parameters
from lifespan_sim.tasks import task_names
from lifespan_tools import base_node
from lifespan_tools.atomic import atomic_write
from rclpy.node import Node


class PolicyNode(Node):
    """Parameters, the loaded policy and the executions (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('policy_node', **kwargs)
        self.p = base_node.declare(self, policy_node_parameters())
        p = self.p
        self.sac = None
        if not p['checkpoint']:
            # Started with no arguments: nothing to run, said once, and the node idles.
            self.get_logger().error('no checkpoint: set the checkpoint parameter to a '
                                    "run's checkpoint.zip (-p checkpoint:=PATH)")
            return
        self.sac, state = checkpoint.load_policy(p['checkpoint'])
        config = state.get('config') or {}
        for key in ('task', 'tool'):
            if not p[key]:
                if key not in config:
                    raise ValueError('%s: no run config in the checkpoint; set the %s '
                                     'parameter' % (p['checkpoint'], key))
                p[key] = config[key]
        if p['task'] not in task_names():
            raise ValueError('task must be one of %s, got %r' % (task_names(), p['task']))
        shapes = (self.sac.observation_space.shape[0], self.sac.action_space.shape[0])
        if shapes != spaces(p['task']):
            raise ValueError('%s takes %d observations and gives %d actions; task %s has '
                             '%d and %d' % ((p['checkpoint'],) + shapes + (p['task'],)
                                            + spaces(p['task'])))
        self.env, self.transport = graph_env(self, p, estimator=False,
                                             log=self.get_logger().warning)

    def execute(self):
        """Wait for the services, run the executions; return ``(rows, summary)``."""
        p = self.p
        if self.sac is None:
            raise ValueError('no checkpoint: set the checkpoint parameter')
        self.transport.wait(float(p['wait_for_services_s']), rul=bool(p['estimate_rul']))
        log = self.get_logger()
        log.info('running %s for %d executions on %s %s' % (
            p['checkpoint'], p['executions'], p['task'], p['tool']))

        def act(obs):
            return self.sac.predict(obs, deterministic=bool(p['deterministic']))[0]

        def rul_of(history):
            return self.transport.estimate_rul(history), None
        rows = []
        for i in range(int(p['executions'])):
            row = run_episodes(act, self.env, 1, int(p['seed']) if i == 0 else None,
                               rul_of if p['estimate_rul'] else None)[0]
            row['trial'] = i
            row.pop('damage', None)
            rows.append(row)
            log.info('execution %d: %s in %d steps, RUL %s%s' % (
                i, 'success' if row['success'] else 'failure', row['steps'],
                '%.4g' % row['rul'] if math.isfinite(row['rul']) else 'none',
                ' (%s)' % row['rul_error'] if row['rul_error'] else ''))
        summary = summarize(rows)
        log.info('summary: %s' % json.dumps(summary))
        if p['output']:
            atomic_write(pathlib.Path(p['output']), json.dumps(
                {'checkpoint': p['checkpoint'], 'task': p['task'], 'tool': p['tool'],
                 'summary': summary, 'rows': rows}, indent=1))
        return rows, summary


def main(args=None) -> int:
    """Run the executions and exit (see the module docstring)."""
    import torch
    torch.set_num_threads(1)

    def work(node):
        if node.sac is None:                # no checkpoint given: idle until shut down
            while node.context.ok():
                time.sleep(0.2)
        else:
            node.execute()
    return base_node.main(PolicyNode, args, work=work,
                          bad_input=base_node.BAD_INPUT + (TransportError,))


if __name__ == '__main__':
    sys.exit(main())
