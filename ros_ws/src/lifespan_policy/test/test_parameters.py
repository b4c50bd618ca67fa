"""The nodes' parameter tables: one declaration, the README and lifespan-train agree with it."""

import pathlib
import re

from lifespan_policy.parameters import (GRAPH_PARAMETERS, LEARNER_PARAMETERS,
                                        policy_node_parameters)
from lifespan_policy.runner import build_parser
from lifespan_tools.params import add_arguments, check, Param, table
import pytest

README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'
ROW = re.compile(r'^\| (`[^|]+`) \|([^|]*)\|([^|]*)\|')


def readme_table(after: str):
    """Return {name: default text} of the first parameter table after ``after``."""
    text = README.read_text()
    lines = text[text.index(after):].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('| parameter |'))
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        m = ROW.match(line)
        names = [n.strip(' `') for n in m.group(1).split(',')]
        second, third = m.group(2).strip(), m.group(3).strip()
        default = third if second in ('string', 'int', 'double', 'bool') else second
        defaults = [d.strip(' `') for d in default.split(',')] if len(names) > 1 \
            else [default.strip(' `')]
        rows.update(zip(names, defaults))
    return rows


def same(text: str, value) -> bool:
    """Whether a README default (``15000``, ``3e-4``, ``false``, ``tool1``) is ``value``."""
    if isinstance(value, bool):
        return text == str(value).lower()
    if isinstance(value, (int, float)):
        return float(text.split()[0]) == pytest.approx(float(value))
    return text == str(value)


def test_the_learner_readme_table_is_the_declared_one():
    rows = readme_table('`learner_node` (trains')
    params = GRAPH_PARAMETERS + LEARNER_PARAMETERS
    assert sorted(rows) == sorted(p.name for p in params)
    wrong = [(p.name, rows[p.name], p.default) for p in params
             if not same(rows[p.name], p.default)]
    assert not wrong, 'README defaults that are not the declared ones: %s' % wrong
    text = README.read_text()
    for p in params:                        # each choice is in the parameter's row
        if p.allowed():
            row = next(line for line in text.splitlines() if line.startswith('| `%s` |' % p.name))
            missing = [c for c in p.allowed() if '`%s`' % c not in row]
            assert not missing, '%s: the README does not list %s' % (p.name, missing)


def test_the_policy_readme_table_names_declared_parameters():
    rows = readme_table('`policy_node` (runs the executions')
    declared = table(policy_node_parameters())
    assert set(rows) <= set(declared) and len(rows) >= 6
    for name, text in rows.items():
        if text not in ('(required)', "''"):
            assert same(text.split(' ')[0], declared[name].default), name


def test_lifespan_train_options_are_the_learners_parameters():
    actions = {a.dest: a for a in build_parser()._actions}
    for p in LEARNER_PARAMETERS + GRAPH_PARAMETERS[:2]:
        if p.name == 'out_dir':
            assert actions['out'].help == p.description
            continue
        action = actions[p.name]
        assert action.option_strings == [p.option]
        assert action.help == p.description
        assert action.default == p.default
        if p.allowed():
            assert tuple(action.choices) == p.allowed()


def test_a_parameter_checks_its_bounds_and_choices():
    size = Param('batch_size', 32, 'minibatch', (1, 10 ** 6))
    mode = Param('arn_mode', 'linear', 'ARN', choices=('linear', 'log'))
    check([size, mode], {'batch_size': 1, 'arn_mode': 'log'})
    with pytest.raises(ValueError, match=r'batch_size must lie in \[1, 1e\+06\], got 0'):
        check([size, mode], {'batch_size': 0})
    with pytest.raises(ValueError, match="arn_mode must be one of .*got 'ln'"):
        check([size, mode], {'arn_mode': 'ln', 'batch_size': 2})
    with pytest.raises(ValueError, match='declared twice'):
        table([size, size])
    import argparse
    parser = argparse.ArgumentParser()
    add_arguments(parser, [size, mode, Param('resume', False, 'continue')])
    args = parser.parse_args(['--batch-size', '64', '--resume'])
    assert (args.batch_size, args.arn_mode, args.resume) == (64, 'linear', True)
    with pytest.raises(SystemExit):
        parser.parse_args(['--arn-mode', 'ln'])
