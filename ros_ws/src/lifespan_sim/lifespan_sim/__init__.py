"""pybullet UR5e, the tool-use tasks, and the sim node."""

from lifespan_sim.quiet import import_pybullet

# Before any module of the package imports it: without its build-time banner.
import_pybullet()

# The task registry registers the tasks' gymnasium ids (lifespan/ObjectMoving-v0, ...).
import lifespan_sim.tasks  # noqa: E402, F401, I100, I202 - after pybullet, for its effect
