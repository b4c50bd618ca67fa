"""
sim_node's parameters, declared once from the task's spec and config (no rclpy here).

:func:`sim_node_parameters` gives the table (:class:`lifespan_tools.params.Param`) that
sim_node declares, with the config's defaults; :func:`sim_config` builds the task config
from the values; :data:`HARDWARE_PARAMETERS` are hardware_node's. The shipped YAML and the
README are tested against them (``test/test_sim_parameters.py``).
"""

import dataclasses
from typing import Callable, Dict, Tuple

from lifespan_sim.base import LOADS_FROM
from lifespan_sim.tasks import task_entry, task_names, TaskSpec
from lifespan_tools.params import Param

#: the first parameter: the rest depend on the task
TASK = Param('task', 'object_moving', 'the task (its rules, scene and state topic)',
             choices=task_names)
#: what sim_node reads itself, not the config
NODE_ONLY = ('task', 'tool', 'seed', 'gui', 'control_period_s', 'tool_broken_topic')


def sim_node_parameters(entry: TaskSpec) -> Tuple[Param, ...]:
    """Return sim_node's parameters for the task ``entry``, defaults from its config."""
    d = entry.config_class()()
    params = [
        TASK,
        Param('tool', d.tool, 'built-in tool id or tool YAML path; may be set between '
              'episodes', read_only=False),
        Param('seed', 0, "seed of the episodes' starts and parameters", (0, 2 ** 31 - 1)),
        Param('gui', False, 'pybullet GUI window (needs a display)'),
        Param('control_period_s', 0.0, "control period (s); 0 = the task's own "
              '(Object-Moving 0.25 s, Door-Opening 0.5 s)', (0.0, 2.0)),
        Param('physics_hz', d.physics_hz, 'physics rate (Hz)', (60.0, 2000.0)),
        Param('loads_from', d.loads_from, "contacts | wrench: the step's loads from the "
              "simulator's contacts, or rebuilt from the flange F/T readings at 500 Hz "
              '(what the robot measures)', choices=LOADS_FROM),
        Param('wrench_noise', d.wrench_noise, 'with loads_from=wrench: the UR5e F/T '
              "sensor's datasheet noise and bias"),
        Param('wrench_smooth_hz', d.wrench_smooth_hz, 'with loads_from=wrench: low-pass on '
              'the wrench before the contacts are rebuilt (Hz; 0 = none)', (0.0, 250.0)),
        Param('wrench_line_hz', d.wrench_line_hz, 'with wrench_noise: longer low-pass that '
              "places the line of action and the force's direction (Hz; 0 = from "
              'wrench_smooth_hz)', (0.0, 250.0)),
        Param('envelope', d.envelope, "the robot's safety envelope holds in the sim (a "
              'force over its limit or a command outside it ends the episode)'),
        Param('envelope_file', d.envelope_file, "safety envelope YAML ('' = the shipped "
              "one, hardware_node's too)"),
        Param('tool_broken_topic', '', 'std_msgs/Bool topic that breaks the tool (e.g. '
              "fea_node's /fea_node/tool_broken from its damage ledger): from the next "
              "reset on, a broken tool touches nothing; '' = the tool never breaks"),
    ]
    for f in dataclasses.fields(d.randomization):
        lo, hi = getattr(d.randomization, f.name)
        params += [Param(f.name + '_min', lo, f.name + ' low', (0.0, 100.0)),
                   Param(f.name + '_max', hi, f.name + ' high', (0.0, 100.0))]
    params += [Param(name, getattr(d, name), text, (lo, hi))
               for name, (lo, hi, text) in entry.rules.node_parameters.items()]
    return tuple(params)


def sim_config(entry: TaskSpec, values: Dict) -> Callable:
    """Return ``tool -> config``: the task config of sim_node's parameter ``values``."""
    cls = entry.config_class()
    d = cls()
    rand_cls = type(d.randomization)
    rand = rand_cls(*[(values[f.name + '_min'], values[f.name + '_max'])
                      for f in dataclasses.fields(rand_cls)])
    fields = {f.name for f in dataclasses.fields(cls)}
    config = {k: v for k, v in values.items() if k in fields and k not in NODE_ONLY}
    if values['control_period_s'] > 0.0:
        config['control_period_s'] = values['control_period_s']
    base = cls(randomization=rand, **config)
    return lambda tool: dataclasses.replace(base, tool=tool)


def hardware_tasks() -> Tuple[str, ...]:
    """Return the registered tasks that have a robot side (TaskSpec.hardware)."""
    return tuple(n for n in task_names() if task_entry(n).hardware is not None)


#: hardware_node's parameters (all read-only)
HARDWARE_PARAMETERS = (
    Param('task', 'object_moving', 'the task on the robot', choices=hardware_tasks),
    Param('tool', 'tool1', 'the mounted tool (door_opening: its ready pose in the sim)'),
    Param('robot_ip', '', 'the UR controller address'),
    Param('fake_robot', False, 'dry run: ur_rtde fake and a synthetic camera'),
    Param('envelope_file', '', "safety envelope YAML ('' = the shipped one)"),
    Param('calibration_file', '', 'table homography JSON (object_moving) or door marker '
          'calibration JSON (door_opening)'),
    Param('network_waiver', '', "the operator's reason to serve the arm to the network "
          "without DDS security ('' = refuse)"),
)
