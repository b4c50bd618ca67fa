"""
One clear line and exit code 2 for a bad argument, in every command-line tool.

Each tool's ``main`` validates what it is given (argparse's own errors already end with
exit code 2 and a usage line); what is found wrong later, while it reads a file or builds
a config (a bad tool id or file, a task a tool does not suit, a missing or malformed
file), raises one of :data:`BAD_INPUT`. :func:`command` turns that into
``<prog>: error: <reason>`` on standard error and exit code 2, with no traceback. Set
``LIFESPAN_TRACEBACK=1`` to see the traceback instead.
"""

import functools
import os
import sys
from typing import Callable

import yaml

#: What a bad argument raises: a bad value (ValueError, with the project's ToolFileError,
#: HistoryError, ConfigError, CheckpointError, EnvelopeError...), a file that cannot be
#: read (OSError), a field a file lacks (KeyError), a file that is not YAML/JSON.
BAD_INPUT = (ValueError, OSError, KeyError, yaml.YAMLError)


def reason(exc: BaseException) -> str:
    """Return one line saying what was wrong."""
    if isinstance(exc, KeyError):
        text = 'missing field %s' % (exc.args[0] if exc.args else '?',)
    else:
        text = str(exc) or type(exc).__name__
    return ' '.join(text.split())


def command(prog: str) -> Callable:
    """Decorate a ``main(argv=None) -> int``: bad input is one line and exit code 2."""
    def wrap(main: Callable) -> Callable:
        @functools.wraps(main)
        def guarded(*args, **kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except BAD_INPUT as exc:
                if os.environ.get('LIFESPAN_TRACEBACK'):
                    raise
                print('%s: error: %s' % (prog, reason(exc)), file=sys.stderr)
                return 2
        return guarded
    return wrap
