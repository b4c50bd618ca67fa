"""
Scripted reference strategies: the same task solved with different parts of the tool.

Object-Moving: push the object to the goal with the front face, touching it at a chosen
offset ``u`` along the face (tool x, m): near the strong side rod, in the middle, or near
the weak one. A proportional law keeps the offset while the tool advances.

The RULs these strategies give need the FEA, which the robot side does not import: they
are compared in :mod:`lifespan_bringup_py.strategies`.
"""

from typing import Dict

import numpy as np


def offset_policy(obs, offset_m: float, max_step_m: float = 0.03) -> np.ndarray:
    """
    Return the action of the front-face push at ``offset_m``, from the observation alone.

    The observation is (ee - object, object - goal). Tool x is world +y, so the contact's
    tool x is -(ee - object)_y; steer it to ``offset_m`` while advancing along +x, and
    nudge the object's lateral error towards the goal.
    """
    dy = -float(obs[1]) - offset_m - 0.5 * float(obs[3])
    return np.array([1.0, np.clip(dy / max_step_m, -1.0, 1.0)])


def push_at_offset(env, offset_m: float, seed: int = 0) -> Dict[str, object]:
    """
    Run one Object-Moving episode pushing with the front face at ``offset_m``.

    Returns ``{'success', 'steps', 'history'}``; ``history`` is the FEA load history.
    """
    obs, _ = env.reset(seed=seed)
    cfg = env.config
    success, steps = False, 0
    for steps in range(1, cfg.max_episode_steps + 1):
        obs, _, terminated, truncated, info = env.step(
            offset_policy(obs, offset_m, cfg.max_step_m))
        if terminated or truncated:
            success = bool(info['task_success'])
            break
    return {'success': success, 'steps': steps, 'history': env.load_history()}


def front_face(tool) -> tuple:
    """(x_min, x_max) of the tool's front face (the outline at its largest y), tool frame."""
    pts = np.asarray(tool.solid.exterior.coords)
    top = pts[np.abs(pts[:, 1] - pts[:, 1].max()) < 1e-6]
    return float(top[:, 0].min()), float(top[:, 0].max())


#: Door-Opening: open-loop action sequences (rotation about x, y, z per step), all from
#: the ready-to-open pose. "press, pull and lift": press the handle straight down with the
#: face above the lever, then pull, lifting as the handle comes back up; "press, then turn
#: while pulling": the same, turning the tool by one step while it starts to pull; "turn
#: to press (hook)": press the handle by turning the tool onto it instead of moving down.
DOOR_STRATEGIES = {
    'press, pull and lift': [[0, 0, -1], [0, -1, 0]] + [[0, -1, 0.5]] * 4,
    'press, then turn while pulling': [[0, 0, -1], [1, -1, 0]] + [[0, -1, 0.5]] * 4,
    'turn to press (hook)': [[-1, 0, 0], [0, -1, 0]] + [[0, -1, 0.5]] * 4,
}


def run_actions(env, actions, seed: int = 0) -> Dict[str, object]:
    """
    Run one episode of open-loop ``actions`` (stopping when the episode ends).

    Returns ``{'success', 'steps', 'history', 'observations'}``.
    """
    obs, _ = env.reset(seed=seed)
    observations, success, steps = [obs], False, 0
    for steps, action in enumerate(actions, start=1):
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        success = bool(info['task_success'])
        if terminated or truncated:
            break
    return {'success': success, 'steps': steps, 'history': env.load_history(),
            'observations': np.array(observations)}
