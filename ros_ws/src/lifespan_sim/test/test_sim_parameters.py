"""sim_node's parameters: one table, the shipped YAML and the README agree with it."""

import pathlib

from lifespan_sim.sim_parameters import sim_config, sim_node_parameters
from lifespan_sim.tasks import task_entry
from lifespan_tools.params import table
import pytest
import yaml

PACKAGE = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.parametrize('task', ['object_moving', 'door_opening'])
def test_the_table_is_the_configs(task):
    entry = task_entry(task)
    params = table(sim_node_parameters(entry))
    d = entry.config_class()()
    for name in ('physics_hz', 'loads_from', 'wrench_noise', 'wrench_smooth_hz',
                 'wrench_line_hz', 'envelope', 'envelope_file'):
        assert params[name].default == getattr(d, name)
    values = {name: p.default for name, p in params.items()}
    assert sim_config(entry, values)('tool2') == entry.config_class()(tool='tool2')
    values.update(physics_hz=480.0, control_period_s=0.1,
                  tool_friction_min=0.25, envelope=False)
    config = sim_config(entry, values)('tool1')
    assert (config.physics_hz, config.control_period_s, config.envelope) == (480.0, 0.1, False)
    assert config.randomization.tool_friction == (0.25, d.randomization.tool_friction[1])


def test_the_shipped_yaml_sets_declared_parameters_to_their_defaults():
    shipped = yaml.safe_load((PACKAGE / 'config' / 'sim_node.yaml').read_text())
    values = shipped['sim_node']['ros__parameters']
    params = table(sim_node_parameters(task_entry(values['task'])))
    assert set(values) <= set(params)
    wrong = {k: (v, params[k].default) for k, v in values.items() if v != params[k].default}
    assert not wrong, 'the YAML differs from the declared defaults: %s' % wrong


def test_the_readme_names_every_parameter():
    text = (PACKAGE / 'README.md').read_text()
    text = text[text.index('## sim_node'):text.index('## Object-Moving')]
    for task in ('object_moving', 'door_opening'):
        for p in sim_node_parameters(task_entry(task)):
            name = p.name
            for end in ('_min', '_max'):
                if name.endswith(end):
                    name = name[:-len(end)] + '_min/max'
            assert '`%s`' % name in text, name
