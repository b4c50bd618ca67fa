"""pybullet UR5e, the tool-use tasks, and the sim node."""

import gymnasium as gym
from lifespan_sim.quiet import import_pybullet

# Before any module of the package imports it: without its build-time banner.
import_pybullet()

for _id, _entry in (('lifespan/ObjectMoving-v0', 'lifespan_sim.object_moving:make_env'),
                    ('lifespan/DoorOpening-v0', 'lifespan_sim.door_opening:make_env')):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, max_episode_steps=None)
