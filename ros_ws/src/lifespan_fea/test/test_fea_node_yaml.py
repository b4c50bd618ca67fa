"""fea_node.yaml holds every parameter fea_node declares, at its default, each explained."""

import dataclasses
import pathlib

from lifespan_fea.service import FeaServiceConfig
import yaml

YAML = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'fea_node.yaml'
#: the node's own parameters beside FeaServiceConfig's (fea_node.FeaNode.__init__)
NODE_ONLY = {'frame_id': 'tool', 'full_damage_map': False}


def test_the_yaml_is_the_node_parameters_at_their_defaults():
    params = yaml.safe_load(YAML.read_text())['fea_node']['ros__parameters']
    defaults = FeaServiceConfig()
    expected = {f.name: getattr(defaults, f.name) for f in dataclasses.fields(defaults)}
    expected.update(NODE_ONLY)
    assert set(params) == set(expected)
    for name, value in expected.items():
        assert params[name] == value, (name, params[name], value)


def test_every_parameter_line_has_a_comment():
    lines = [line for line in YAML.read_text().splitlines()
             if line.startswith('    ') and ':' in line]
    bare = [line.strip() for line in lines if '#' not in line]
    assert not bare, 'parameters without a comment: %s' % bare
