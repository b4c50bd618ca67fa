"""
Where Object-Moving's vertical contact force comes from (issue: out-of-plane loads).

A front-face push on Tool1 (the middle of the face), 3 seeds. At every substep with a
tool-object contact it prints the vertical force against the in-plane force, whether the
vertical force opposes the tool's vertical sliding on the object, and the two bodies'
vertical speeds. It then repeats with the tool's friction near zero and with pybullet's
pyramid friction instead of the cone.

Usage::

    env/run.sh python scripts/studies/sim/vertical_friction.py
"""

from lifespan_bringup_py.strategies import face_offsets
from lifespan_sim.contacts import _force_rows
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import offset_policy
import numpy as np


def measure(env, seeds=3):
    """Return per-substep (F_z, |F_xy|, v_z tool, v_z object) over the pushes."""
    c, robot = env.client, env.robot
    u = face_offsets(env.tool)[0.0]
    rows = []

    def hook(_):
        contacts = [p for p in robot._contact_points(bodyA=robot.body) if p[2] == env.object]
        found = _force_rows(contacts, set(robot.tool_links))
        if not found:
            return
        f = np.sum([np.add(r[3:6], r[6:9]) for r in found], axis=0)
        tool_v = c.getLinkState(robot.body, robot.tool_links[0], computeLinkVelocity=1)[6]
        rows.append((f[2], np.hypot(f[0], f[1]), tool_v[2], c.getBaseVelocity(env.object)[0][2]))
    env.substep_hook = hook
    for seed in range(seeds):
        obs, _ = env.reset(seed=seed)
        for _ in range(env.config.max_episode_steps):
            obs, _, terminated, truncated, _ = env.step(
                offset_policy(obs, u, env.config.max_step_m))
            if terminated or truncated:
                break
    env.substep_hook = None
    return np.array(rows)


def report(name, rows):
    fz, fxy, vt, vo = rows.T
    ratio = np.abs(fz) / np.maximum(fxy, 1e-9)
    opposing = np.mean(np.sign(fz) == -np.sign(vt - vo))
    print('%-28s %5d substeps | |Fz|/|Fxy| median %.3f (25-95%%: %.3f-%.3f) | Fz opposes the '
          'vertical sliding %.0f%% | median |vz| tool %.4f, object %.4f m/s'
          % (name, len(rows), np.median(ratio), np.quantile(ratio, 0.25),
             np.quantile(ratio, 0.95), 100 * opposing, np.median(np.abs(vt)),
             np.median(np.abs(vo))))


def main():
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
    report('shipped', measure(env))
    env.client.setPhysicsEngineParameter(enableConeFriction=0)
    report('pyramid friction', measure(env))
    env.client.setPhysicsEngineParameter(enableConeFriction=1)
    set_friction = env.robot.set_tool_friction
    env.robot.set_tool_friction = lambda mu: set_friction(1e-4)
    report('tool friction 1e-4', measure(env))
    env.close()


if __name__ == '__main__':
    main()
