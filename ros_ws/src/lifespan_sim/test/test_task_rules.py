"""
One Task for sim and robot: the envs' episodes are those recorded before the rules moved.

``data/reference_episodes.json`` holds three episodes per task recorded with the envs as
they were before :mod:`lifespan_sim.tasks` took over their reward, success and
truncation (same seeds, same action stream); today's envs must give them bit for bit,
but for the last digits of the flange force, which follow the CPU (:data:`WRENCH_TOL_N`).
Re-recorded once since, for a deliberate physics-side change: the closed-form inverse
kinematics (:func:`lifespan_sim.ur5e.nearest_ik`) replaced the Newton iterations, whose
answers it matches to 2e-7 rad; against the old recording the episodes kept their lengths
and flags, observations within 3.5e-4 and rewards within 1.1e-4. Re-recorded a second time
(2026-12-22) for the floor guard (:meth:`lifespan_sim.base.ToolTaskEnv._guard_floor`): no
contact that carries a force is lost, but Bullet's contact manifolds of the tool-floor and
robot-floor pairs no longer exist, so the solver takes the other contacts in another
order and the last digits move, then grow along an episode. Against the recording before
it: lengths and flags kept; Object-Moving observations within 7e-4 and rewards within
2.7e-4; Door-Opening, whose latch amplifies them, observations within 3.8e-3 and rewards
within 2.2e-2.
"""

from dataclasses import replace
import json
import pathlib

import gymnasium as gym
import lifespan_sim  # noqa: F401  (registers the envs)
from lifespan_sim.tasks import DoorOpeningTask, make_task, ObjectMovingTask, task_entry, TASKS
import numpy as np
import pytest

REFERENCE = pathlib.Path(__file__).parent / 'data' / 'reference_episodes.json'
ENV_IDS = {'object_moving': 'lifespan/ObjectMoving-v0',
           'door_opening': 'lifespan/DoorOpening-v0'}


def record(task: str):
    """
    Return the episodes of :data:`REFERENCE`'s recipe (seeds 0-2, action stream 7).

    Recorded before the sim had the robot's safety envelope: its recipe's random actions
    cross it, so it runs without it (``envelope=False``); the envelope has tests of its own
    (test_sim_envelope.py).
    """
    env = gym.make(ENV_IDS[task], envelope=False).unwrapped
    rng = np.random.default_rng(7)
    episodes = []
    try:
        for seed in (0, 1, 2):
            obs, _ = env.reset(seed=seed)
            rows, done = [obs.tolist()], False
            while not done:
                a = rng.uniform(-1, 1, env.action_space.shape)
                if task == 'door_opening' and len(rows) <= 3:     # press, then pull
                    a = np.array([0.0, -0.3, -1.0]) if len(rows) <= 1 else \
                        np.array([0.0, -1.0, -0.2])
                obs, r, term, trunc, info = env.step(a)
                rows.append([obs.tolist(), float(r), bool(term), bool(trunc),
                             bool(info['task_success']), float(info['ee_wrench'][0])])
                done = term or trunc
            episodes.append(rows)
    finally:
        env.close()
    return episodes


#: How far the step's flange force may move from the recording (N). It is a float64 mean
#: over the step's substeps, and its last digits follow the CPU: on a 2-core AMD EPYC
#: machine (2026-12-21) it differed by up to 7.8e-13 N (largest 90 N) from the recording
#: of another machine, while every observation, reward and flag was bit for bit.
WRENCH_TOL_N = 1e-9


@pytest.mark.parametrize('task', sorted(ENV_IDS))
def test_the_envs_give_the_recorded_episodes_bit_for_bit(task):
    """Observations, rewards and flags bit for bit; the flange force to WRENCH_TOL_N."""
    reference = json.loads(REFERENCE.read_text())[task]
    episodes = record(task)
    assert [len(e) for e in episodes] == [len(e) for e in reference]
    for got, want in zip(episodes, reference):
        assert got[0] == want[0]                                  # the reset's observation
        for row, recorded in zip(got[1:], want[1:]):
            assert json.dumps(row[:5]) == json.dumps(recorded[:5])
            assert abs(row[5] - recorded[5]) <= WRENCH_TOL_N, (row[5], recorded[5])


def test_the_recorded_door_episodes_include_a_success():
    reference = json.loads(REFERENCE.read_text())['door_opening']
    assert any(row[4] for episode in reference for row in episode[1:])


def test_the_registry_is_the_one_place_of_the_tasks():
    assert sorted(TASKS) == ['door_opening', 'object_moving']
    for name in TASKS:
        entry = task_entry(name)
        task, config = make_task(name)
        assert task.name == name and entry.rules is type(task)
        env = entry.env_class()(config)
        try:
            assert env.action_space.shape == (task.action_size,)
            assert env.observation_space.shape == (task.observation_size,)
        finally:
            env.close()
    with pytest.raises(ValueError, match='task must be one of'):
        task_entry('pouring')


def test_object_moving_rules_by_hand():
    task, cfg = make_task('object_moving')
    obs = np.array([-0.10, 0.02, 0.03, -0.04], dtype=np.float32)
    out = task.outcome(obs, 3)
    d_ee = float(np.linalg.norm(obs[:2]))
    assert out.reward == -float(abs(obs[2]) + abs(obs[3]) + 0.5 * d_ee)
    assert out.success and not out.truncated                     # 0.05 m from the goal
    far = np.array([-0.1, 0.0, 0.2, 0.0], dtype=np.float32)
    assert task.outcome(far, 19).truncated is False
    assert task.outcome(far, 20).truncated is True
    start = np.array([0, 0, 0.44 - 0.64, 0.0 - 0.02], dtype=np.float32)
    assert task.start_problem(start) == ''
    assert 'put the object back' in task.start_problem(np.zeros(4, dtype=np.float32))
    assert isinstance(task, ObjectMovingTask)


def test_door_opening_rules_by_hand():
    task, cfg = make_task('door_opening')
    assert isinstance(task, DoorOpeningTask)
    target = cfg.target_angle_rad
    short = np.array([0, 0, 0, 0.3, 0.5 * target], dtype=np.float32)
    assert cfg.handle_reward == 0.0 and cfg.unlatch_rad == 0.25
    assert task.outcome(short, 2).reward == pytest.approx(0.5)
    done = np.array([0, 0, 0, 0.3, target + 0.01], dtype=np.float32)
    out = task.outcome(done, 4)
    # success at step 4 of 6: the bonus (1 + 6 - 4) times the angle, plus the extra (2)
    assert cfg.success_extra == 2.0
    assert out.success and out.reward == pytest.approx((target + 0.01) / target * 3 + 2.0,
                                                       rel=1e-6)
    # with handle_reward (off by default): its share of the handle's progress
    task = DoorOpeningTask(replace(cfg, handle_reward=0.5))
    # half the target, the door open: the handle's progress is 1
    assert task.outcome(short, 2).reward == pytest.approx(0.5 + 0.5)
    pressing = np.array([0, 0, 0, 0.1, 0.0], dtype=np.float32)     # shut, 0.1 of 0.25
    assert task.outcome(pressing, 1).reward == pytest.approx(0.5 * 0.1 / 0.25, rel=1e-6)
    lifted = np.array([0, 0, 0, -0.01, 0.0], dtype=np.float32)     # against the stop
    assert task.outcome(lifted, 1).reward == pytest.approx(0.0)
    assert task.outcome(done, 4).reward == pytest.approx(
        ((target + 0.01) / target + 0.5) * 3 + 2.0, rel=1e-6)
    assert task.outcome(short, 6).truncated
    assert task.start_problem(np.zeros(5, dtype=np.float32)) == ''
    assert 'not back within' in task.start_problem(short)


def test_door_success_extra_is_added_on_the_success_step_only():
    from lifespan_sim.door_opening import DoorOpeningConfig
    task = DoorOpeningTask(DoorOpeningConfig(success_extra=6.0, handle_reward=0.0))
    target = task.config.target_angle_rad
    done = np.array([0, 0, 0, 0.3, target + 0.01], dtype=np.float32)
    short = np.array([0, 0, 0, 0.3, 0.5 * target], dtype=np.float32)
    assert task.outcome(done, 4).reward == pytest.approx((target + 0.01) / target * 3 + 6.0,
                                                         rel=1e-6)
    assert task.outcome(short, 2).reward == pytest.approx(0.5)
    with pytest.raises(ValueError, match='success_extra'):
        DoorOpeningConfig(success_extra=-1.0)
    with pytest.raises(ValueError, match='handle_reward'):
        DoorOpeningConfig(handle_reward=-0.5)
