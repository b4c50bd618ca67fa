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

from lifespan_policy.client_node import graph_env
from lifespan_policy.graph_env import TransportError
from lifespan_policy.parameters import GRAPH_PARAMETERS, LEARNER_PARAMETERS
from lifespan_policy.train import TIME_LIMITS, TrainConfig
from lifespan_tools import base_node
from rclpy.node import Node


class LearnerNode(Node):
    """Parameters, clients and the training run (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('learner_node', **kwargs)
        self.p = p = base_node.declare(self, GRAPH_PARAMETERS + LEARNER_PARAMETERS)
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
    return base_node.main(LearnerNode, args, work=lambda node: node.train(),
                          bad_input=base_node.BAD_INPUT + (TransportError,))


if __name__ == '__main__':
    sys.exit(main())
