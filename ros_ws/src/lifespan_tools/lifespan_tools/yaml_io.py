"""
YAML loading that reads every number as a number.

PyYAML's default resolver follows YAML 1.1, where ``1e62`` (an exponent without a sign or
a dot) is a string. Tool and config files are full of such numbers, so this loader adds
the YAML 1.2 float pattern to a private subclass of ``SafeLoader``.
"""

import re
from typing import Any

import yaml


class NumberLoader(yaml.SafeLoader):
    """SafeLoader that also resolves ``1e62``, ``2E9`` and ``.5e-3`` as floats."""


NumberLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list('-+0123456789.'))


def yaml_problem(exc: Exception) -> str:
    """Return a YAML error in one line: where (line, column) and what."""
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None) or str(exc)
    where = ' at line %d, column %d' % (mark.line + 1, mark.column + 1) if mark else ''
    return ' '.join(('not YAML%s: %s' % (where, problem)).split())


def load_yaml(text: str) -> Any:
    """Parse YAML text with :class:`NumberLoader`."""
    return yaml.load(text, Loader=NumberLoader)
