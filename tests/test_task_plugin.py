"""
A task is one plug-in: a third task, defined and registered here, no project file touched.

It runs through sim_node and a short training run.

The toy task, Reach, moves the tool over the table to a goal point: obs = ee - goal
(m), reward -|ee - goal|, success within 3 cm, T = 10. Its scene is Object-Moving's
(the env subclasses it; the object stays where it is put, out of the way).
"""

from dataclasses import dataclass
import time

from geometry_msgs.msg import PoseStamped
from graph_harness import Spinning
import gymnasium as gym
from lifespan_interfaces.srv import ResetEpisode, StepEpisode
from lifespan_policy import runner
from lifespan_policy.train import TrainConfig
from lifespan_sim import tasks
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.sim_node import SimNode
from lifespan_sim.tasks import Outcome, register, Task, TaskSpec, TaskState, unregister
import numpy as np
import pytest
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class ReachConfig(ObjectMovingConfig):
    """Object-Moving's scene, the goal put beside the start, the object far from it."""

    goal_xy_m: tuple = (0.30, 0.12)
    reach_radius_m: float = 0.03
    max_episode_steps: int = 10
    object_start_low_m: tuple = (0.70, 0.28)
    object_start_high_m: tuple = (0.71, 0.29)


class ReachTask(Task):
    """The toy task's rules."""

    name = 'toy_reach'
    action_size, observation_size = 2, 2
    measure_name = 'goal_distance_m'

    def outcome(self, obs, steps: int) -> Outcome:
        d = float(np.linalg.norm(obs))
        success = d <= self.config.reach_radius_m
        return Outcome(-d, success, (not success) and steps >= self.config.max_episode_steps)

    @staticmethod
    def measure(obs) -> float:
        return float(np.linalg.norm(np.asarray(obs, dtype=float)))

    def step_reward_bound(self) -> float:
        span = np.subtract(self.config.workspace_high_m, self.config.workspace_low_m)
        return float(np.linalg.norm(span))

    def success_threshold(self):
        return 'reach radius', float(self.config.reach_radius_m)

    def state(self, obs):
        x, y = np.asarray(obs, dtype=float) + self.config.goal_xy_m
        return float(x), float(y), 0.0


class ReachEnv(ObjectMovingEnv):
    """Object-Moving's arm and scene under Reach's rules and observation."""

    def __init__(self, config: ReachConfig = ReachConfig(), render_mode=None, gui=False):
        super().__init__(config, render_mode=render_mode, gui=gui)
        self.task = ReachTask(config)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)

    def _obs(self) -> np.ndarray:
        return (self.ee_xy() - self.goal).astype(np.float32)


@pytest.fixture
def reach():
    spec = register(TaskSpec('toy_reach', ReachTask, ReachConfig, ReachEnv,
                             TaskState('~/reach_point', 'pose'), 'final tool-goal distance (m)',
                             gym_id='toy/Reach-v0'))
    yield spec
    unregister('toy_reach')
    assert 'toy_reach' not in tasks.TASKS and 'toy/Reach-v0' not in gym.registry


def test_the_toy_task_runs_through_sim_node(reach, ros_context):
    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter('tool', value='tool1'), Parameter('task', value='toy_reach')])
    g = Spinning(ros_context, node)
    try:
        poses = g.subscribe(PoseStamped, '/sim_node/reach_point')
        deadline = time.monotonic() + 10.0
        while node.state_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        reset, step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
        r = g.call(reset, ResetEpisode.Request(seed=1))
        assert r.success, r.message
        obs = np.asarray(r.observation)
        assert obs.shape == (2,) and obs[0] < 0              # the tool starts short of x
        first = float(np.linalg.norm(obs))
        for _ in range(10):
            r = g.call(step, StepEpisode.Request(action=[float(a) for a in np.clip(
                -np.asarray(r.observation) / 0.03, -1, 1)]))
            assert r.success, r.message
            if r.terminated or r.truncated:
                break
        assert r.terminated and r.task_success and not r.robot_fault
        assert float(np.linalg.norm(r.observation)) <= 0.03 < first
        assert r.task_reward == pytest.approx(-float(np.linalg.norm(r.observation)), rel=1e-5)
        while not poses and time.monotonic() < deadline:
            time.sleep(0.05)
        assert poses, 'no state message on ~/reach_point'
        assert poses[-1].pose.position.x == pytest.approx(r.observation[0] + 0.30, abs=1e-6)
    finally:
        g.close()


def test_the_toy_task_trains(reach, tmp_path):
    with pytest.raises(ValueError, match='task must be one of'):
        TrainConfig(task='toy_reach_nosuch')
    config = TrainConfig(method='baseline', task='toy_reach', tool='tool1', seed=0,
                         learning_starts=20, batch_size=16)
    out = tmp_path / 'run'
    runner.run(config, 60, str(out), checkpoint_every=3)
    rows = (out / 'episodes.csv').read_text().splitlines()
    assert rows[0].startswith('episode,') and len(rows) >= 1 + 60 // 10
    assert (out / 'checkpoint.zip').is_file()
    env = gym.make('toy/Reach-v0', tool='tool1')
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (2,)
    finally:
        env.close()


def test_a_spec_that_does_not_agree_is_refused():
    with pytest.raises(ValueError, match='rules.name'):
        register(TaskSpec('toy_other', ReachTask, ReachConfig, ReachEnv,
                          TaskState('~/p', 'pose'), 'x (m)'))
    with pytest.raises(ValueError, match='registered already'):
        register(TaskSpec('object_moving', tasks.ObjectMovingTask, ReachConfig, ReachEnv,
                          TaskState('~/p', 'pose'), 'x (m)'))
    with pytest.raises(ValueError, match='state.kind'):
        register(TaskSpec('toy_reach', ReachTask, ReachConfig, ReachEnv,
                          TaskState('~/p', 'image'), 'x (m)'))
    assert 'toy_reach' not in tasks.TASKS
