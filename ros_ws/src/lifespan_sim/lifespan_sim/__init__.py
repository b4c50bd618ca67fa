"""pybullet UR5e, the tool-use tasks, and the sim and hardware nodes."""

import gymnasium as gym

if 'lifespan/ObjectMoving-v0' not in gym.registry:
    gym.register(id='lifespan/ObjectMoving-v0',
                 entry_point='lifespan_sim.object_moving:make_env', max_episode_steps=None)
