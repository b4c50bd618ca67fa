"""
A node's parameters, declared once in a table of :class:`Param`.

The table builds the node's ROS parameters (:func:`lifespan_tools.base_node.declare`), its
command-line options (:func:`add_arguments`) and its checks (:func:`check`). A node whose
parameters are a validated config dataclass gets its table from it
(:func:`from_dataclass`: the defaults, the docstring's ``:param:`` entries, the ranges).

A parameter has a name, a default (its type is the default's), a description, and either
numeric bounds or a set of choices. The ROS side (``ParameterDescriptor`` with its range)
is built by the node packages' adapters from the same fields, so a description or a bound
is written in one place.
"""

import argparse
from dataclasses import dataclass, fields
from typing import Callable, Dict, Iterable, Optional, Sequence, Tuple, Union

from lifespan_tools.param_docs import param_descriptions


@dataclass(frozen=True)
class Param:
    """
    One parameter.

    :param name: its ROS name (``batch_size``); the option is ``--batch-size``.
    :param default: its default, which also gives its type (bool, int, float, str).
    :param description: one line: what it sets, with its unit.
    :param bounds: (low, high) of a number, inclusive; None: any.
    :param choices: the allowed values of a string, or a function returning them (read
        when used: e.g. the registered tasks); empty: any.
    :param read_only: a node's parameter that cannot be set after start (most).
    """

    name: str
    default: object
    description: str
    bounds: Optional[Tuple[float, float]] = None
    choices: Union[Tuple, Callable[[], Tuple]] = ()
    read_only: bool = True

    @property
    def option(self) -> str:
        """Return the command-line option of the parameter."""
        return '--' + self.name.replace('_', '-')

    def allowed(self) -> Tuple:
        """Return the allowed values (empty: any)."""
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def problem(self, value) -> str:
        """Return why ``value`` is not allowed, or ''."""
        allowed = self.allowed()
        if allowed and value not in allowed:
            return '%s must be one of %s, got %r' % (self.name, allowed, value)
        if self.bounds is not None and not (self.bounds[0] <= value <= self.bounds[1]):
            return '%s must lie in [%g, %g], got %r' % (self.name, self.bounds[0],
                                                        self.bounds[1], value)
        return ''


def from_dataclass(cls, bounds: Optional[Dict[str, Tuple[float, float]]] = None
                   ) -> Tuple[Param, ...]:
    """
    Return the table of a config dataclass: one read-only Param per field.

    The default is the field's, the description its ``:param:`` entry in the class's
    docstring (:func:`~lifespan_tools.param_docs.param_descriptions`), the bounds those
    given by name. ValueError if a field has no description.
    """
    defaults, text = cls(), param_descriptions(cls)
    missing = [f.name for f in fields(cls) if not text.get(f.name)]
    if missing:
        raise ValueError('%s: no :param: description of %s' % (cls.__name__, missing))
    return tuple(Param(f.name, getattr(defaults, f.name), text[f.name],
                       (bounds or {}).get(f.name)) for f in fields(cls))


def table(params: Iterable[Param]) -> Dict[str, Param]:
    """Return ``params`` by name; ValueError on a name given twice."""
    out: Dict[str, Param] = {}
    for p in params:
        if p.name in out:
            raise ValueError('parameter %r is declared twice' % p.name)
        out[p.name] = p
    return out


def check(params: Sequence[Param], values: Dict) -> None:
    """Raise ValueError naming every value of ``values`` its parameter does not allow."""
    problems = [p.problem(values[p.name]) for p in params if p.name in values]
    problems = [p for p in problems if p]
    if problems:
        raise ValueError('; '.join(problems))


def add_arguments(parser: argparse.ArgumentParser, params: Sequence[Param]) -> None:
    """
    Add one option per parameter: ``--name`` with its type, default, choices and help.

    A bool parameter whose default is false becomes a flag (``store_true``).
    """
    for p in params:
        if isinstance(p.default, bool):
            if p.default:
                raise ValueError('%s: a true bool is no command-line flag' % p.name)
            parser.add_argument(p.option, action='store_true', help=p.description)
            continue
        parser.add_argument(p.option, type=type(p.default), default=p.default,
                            choices=p.allowed() or None, help=p.description)
