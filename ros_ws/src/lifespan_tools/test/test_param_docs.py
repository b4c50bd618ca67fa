"""Parameter descriptions read from a config dataclass's docstring."""

from dataclasses import dataclass

from lifespan_tools.param_docs import param_descriptions


@dataclass(frozen=True)
class Example:
    """
    A config.

    :param rate_hz: the rate, Hz (see :func:`~pkg.module.helper` and
        :class:`Other`), continued on a second line.
    :param mode: ``'fast'`` or ``'slow'``.

    Not a parameter: this paragraph ends the list.
    """

    rate_hz: float = 1.0
    mode: str = 'fast'


def test_descriptions_are_the_docstring_entries_in_plain_text():
    d = param_descriptions(Example)
    assert d == {'rate_hz': 'the rate, Hz (see helper and Other), continued on a second line.',
                 'mode': "'fast' or 'slow'."}


def test_a_class_without_a_docstring_has_none():
    class Bare:
        pass
    Bare.__doc__ = None
    assert param_descriptions(Bare) == {}


def test_a_config_dataclass_gives_its_parameter_table():
    """Defaults, the docstring's descriptions and the ranges given by name; every field."""
    import argparse

    import pytest

    from lifespan_tools.params import add_arguments, check, from_dataclass
    table = from_dataclass(Example, {'rate_hz': (0.5, 10.0)})
    assert [(p.name, p.default, p.bounds, p.read_only) for p in table] == [
        ('rate_hz', 1.0, (0.5, 10.0), True), ('mode', 'fast', None, True)]
    assert table[0].description.startswith('the rate, Hz')
    with pytest.raises(ValueError, match=r'rate_hz must lie in \[0.5, 10\]'):
        check(table, {'rate_hz': 20.0})
    parser = argparse.ArgumentParser()
    add_arguments(parser, table)
    assert parser.parse_args(['--rate-hz', '2']).rate_hz == 2.0

    @dataclass(frozen=True)
    class Undocumented:
        """:param a: described."""

        a: int = 1
        b: int = 2
    with pytest.raises(ValueError, match="no :param: description of \\['b'\\]"):
        from_dataclass(Undocumented)
