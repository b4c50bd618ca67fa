"""
learner_node: SAC with the lifespan reward, trained through the graph.

It drives the robot node (``sim_node`` or ``hardware_node``) through its ``reset`` /
``step`` services and asks ``fea_node``'s ``estimate_rul`` for each episode's RUL, through
:class:`~lifespan_policy.graph_env.GraphTaskEnv`. Everything else is the in-process run of
:func:`lifespan_policy.runner.run`: the same SAC, lifespan replay buffer, checkpoints,
``--resume``, episode CSV and tensorboard scalars.

Service calls are made from the training thread, never from a callback: the node is spun by
an executor in its own thread, and each call waits on its future with a timeout
(:func:`lifespan_tools.guard.call`; no ``spin_until_future_complete``, whose per-call cost
grows over a run, ros2/rclpy#1374). ``reset`` and ``estimate_rul`` are retried up to
``retries`` times after a timeout; ``step`` is never retried (it moves the robot), so a lost
step ends its episode, which is marked and gets no life reward.

The node trains to ``timesteps`` (or ``episodes``), writes its last checkpoint and exits.
``fea_node`` should run its fast path (``full_damage_map`` false, its default): the learner
needs the RUL only, and warns once if the reply carries a damage map.
"""

import sys

from lifespan_policy.client_node import declare, graph_env, GRAPH_PARAMETERS, run_node
from lifespan_policy.runner import DEFAULT_CHECKPOINT_EVERY, DEFAULT_TIMESTEPS
from lifespan_policy.train import METHODS, TIME_LIMITS, TrainConfig
from rclpy.node import Node

_D = TrainConfig()
LEARNER_PARAMETERS = {
    'method': (_D.method, 'ours | baseline | static | torque', None),
    'seed': (_D.seed, 'seeds SAC, torch and the episodes', (0, 2 ** 31 - 1)),
    'timesteps': (DEFAULT_TIMESTEPS, 'training steps', (1, 10 ** 9)),
    'episodes': (0, 'also stop after this many episodes (0: no limit)', (0, 10 ** 9)),
    'learning_starts': (_D.learning_starts, 'random steps before the first update',
                        (0, 10 ** 9)),
    'batch_size': (_D.batch_size, "SAC's minibatch (the paper's B = 32)", (1, 10 ** 6)),
    'learning_rate': (_D.learning_rate, "Adam's step of SAC's networks and entropy "
                      'coefficient (the paper gives none)', (1e-8, 1.0)),
    'tau': (_D.tau, "the target critics' Polyak factor (the paper gives none)", (1e-6, 1.0)),
    'arn_mode': (_D.arn_mode, 'linear (the paper) | log', None),
    'time_limit': ('task', "the critic at the time limit: task (the task's rule) | bootstrap "
                   '| terminal', None),
    'checkpoint_every': (DEFAULT_CHECKPOINT_EVERY, 'episodes between checkpoints',
                         (1, 10 ** 6)),
    'out_dir': ('out/learner', 'run folder: checkpoint.zip, episodes.csv, tb/', None),
    'resume': (False, 'continue from out_dir/checkpoint.zip', None),
    'tensorboard': (False, 'tensorboard scalars to out_dir/tb', None),
}


class LearnerNode(Node):
    """Parameters, clients and the training run (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('learner_node', **kwargs)
        self.p = declare(self, GRAPH_PARAMETERS)
        self.p.update(declare(self, LEARNER_PARAMETERS))
        p = self.p
        if p['method'] not in METHODS:
            raise ValueError('method must be one of %s, got %r' % (METHODS, p['method']))
        if p['arn_mode'] not in ('linear', 'log'):
            raise ValueError("arn_mode must be 'linear' or 'log', got %r" % p['arn_mode'])
        if p['time_limit'] not in TIME_LIMITS:
            raise ValueError('time_limit must be one of %s, got %r'
                             % (tuple(TIME_LIMITS), p['time_limit']))
        if not str(p['out_dir']):
            raise ValueError('out_dir must name a folder')
        self.config = TrainConfig(method=p['method'], task=p['task'], tool=p['tool'],
                                  seed=int(p['seed']), learning_starts=int(p['learning_starts']),
                                  batch_size=int(p['batch_size']), arn_mode=p['arn_mode'],
                                  learning_rate=float(p['learning_rate']),
                                  tau=float(p['tau']),
                                  bootstrap_time_limit=TIME_LIMITS[p['time_limit']])
        self.env, self.transport = graph_env(self, p, log=self.get_logger().warning)

    def train(self, progress=sys.stderr):
        """Wait for the services, then train or resume; return the SAC and episode rows."""
        from lifespan_policy.runner import run
        p = self.p
        self.transport.wait(float(p['wait_for_services_s']))
        self.get_logger().info('training %s on %s %s, seed %d, through %s / %s / %s' % (
            p['method'], p['task'], p['tool'], p['seed'], p['reset_service'],
            p['step_service'], p['rul_service']))
        sac, rows = run(self.config, int(p['timesteps']), p['out_dir'],
                        int(p['checkpoint_every']), bool(p['resume']), progress=progress,
                        episodes=int(p['episodes']), tensorboard=bool(p['tensorboard']),
                        env=self.env)
        self.get_logger().info('done: %d episodes, %d timesteps, %d service calls, %d '
                               'episodes without RUL' % (
                                   len(rows), sac.num_timesteps, self.transport.calls,
                                   sac.replay_buffer.failed_values))
        return sac, rows


def main(args=None) -> int:
    """Train through the graph until done (see the module docstring)."""
    import torch
    torch.set_num_threads(1)
    return run_node(LearnerNode, lambda node: node.train(), args)


if __name__ == '__main__':
    sys.exit(main())
