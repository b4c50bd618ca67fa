"""
The parameters of learner_node, policy_node and the graph clients, declared once.

Each table is a tuple of :class:`lifespan_tools.params.Param`: the nodes declare their ROS
parameters from it (:func:`lifespan_policy.client_node.declare`), ``lifespan-train`` builds
its options from the learner's (:func:`lifespan_policy.runner.build_parser`), and the
policy README's tables are tested against it (``test/test_parameters.py``).
"""

from lifespan_policy.arn import MODES as ARN_MODES
from lifespan_policy.train import METHODS, TIME_LIMITS, TrainConfig
from lifespan_sim.tasks import task_names
from lifespan_tools.params import Param

#: training steps of a run unless told (lifespan-train --timesteps, learner_node timesteps)
DEFAULT_TIMESTEPS = 15_000
#: episodes between checkpoints unless told
DEFAULT_CHECKPOINT_EVERY = 25
_D = TrainConfig()
SEED_RANGE = (0, 2 ** 31 - 1)

#: every node that talks to the robot node and fea_node
GRAPH_PARAMETERS = (
    Param('task', _D.task, "the robot node's task", choices=task_names),
    Param('tool', _D.tool, "tool id or YAML path sent to estimate_rul (the robot node's "
          'tool)'),
    Param('reset_service', 'reset', "the robot node's reset service"),
    Param('step_service', 'step', "the robot node's step service"),
    Param('rul_service', 'estimate_rul', "fea_node's estimate_rul service"),
    Param('service_timeout_s', 30.0, 'timeout of one service call (s)', (0.01, 3600.0)),
    Param('retries', 2, 'retries of reset and estimate_rul after a timeout (step: none)',
          (0, 10)),
    Param('wait_for_services_s', 30.0, 'how long to wait for the services at start (s)',
          (0.0, 3600.0)),
)

#: learner_node's own (beside GRAPH_PARAMETERS); lifespan-train's options too
LEARNER_PARAMETERS = (
    Param('method', _D.method, 'the life reward: ' + ' | '.join(METHODS), choices=METHODS),
    Param('seed', _D.seed, 'seeds SAC, torch and the episodes', SEED_RANGE),
    Param('timesteps', DEFAULT_TIMESTEPS, 'training steps', (1, 10 ** 9)),
    Param('episodes', 0, 'also stop after this many episodes (0: no limit)', (0, 10 ** 9)),
    Param('learning_starts', _D.learning_starts, 'random steps before the first update',
          (0, 10 ** 9)),
    Param('batch_size', _D.batch_size, "SAC's minibatch (the paper's B = 32)", (1, 10 ** 6)),
    Param('learning_rate', _D.learning_rate, "Adam's step of SAC's networks and entropy "
          'coefficient (the paper gives none)', (1e-8, 1.0)),
    Param('tau', _D.tau, "the target critics' Polyak factor (the paper gives none)",
          (1e-6, 1.0)),
    Param('arn_mode', _D.arn_mode, 'linear (the paper) | log', choices=ARN_MODES),
    Param('time_limit', 'task', "the critic at the time limit: task (the task's rule) | "
          'bootstrap | terminal', choices=tuple(TIME_LIMITS)),
    Param('checkpoint_every', DEFAULT_CHECKPOINT_EVERY, 'episodes between checkpoints',
          (1, 10 ** 6)),
    Param('out_dir', 'out/learner', 'run folder: checkpoint.zip, episodes.csv, tb/'),
    Param('resume', False, 'continue from out_dir/checkpoint.zip'),
    Param('tensorboard', False, 'tensorboard scalars to out_dir/tb'),
)

#: policy_node's own, and its task and tool ('' = the checkpoint's)
POLICY_PARAMETERS = (
    Param('task', '', "the robot node's task ('' = the checkpoint's)"),
    Param('tool', '', "tool sent to estimate_rul ('' = the checkpoint's)"),
    Param('checkpoint', '', 'checkpoint.zip of a trained run (required)'),
    Param('executions', 10, 'episodes to run', (1, 10 ** 6)),
    Param('seed', 10000, 'seed of the executions (their starts and parameters in the sim)',
          SEED_RANGE),
    Param('deterministic', True, 'the mean action (true) or a sampled one'),
    Param('estimate_rul', True, "ask fea_node for each execution's RUL"),
    Param('output', '', "JSON file for the rows and the summary ('' = none)"),
)


def policy_node_parameters():
    """Return policy_node's whole table: the graph's, its task and tool replaced."""
    own = {p.name for p in POLICY_PARAMETERS}
    return tuple(p for p in GRAPH_PARAMETERS if p.name not in own) + POLICY_PARAMETERS
