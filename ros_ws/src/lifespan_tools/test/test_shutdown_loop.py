"""The spin loop of lifespan_tools.shutdown: a shutdown during a spin ends it quietly."""

from lifespan_tools.shutdown import spin_until_shutdown
import pytest


def test_an_error_raised_by_the_shutdown_ends_the_loop_quietly():
    state = {'ok': True, 'spins': 0}

    def spin_once(_):
        state['spins'] += 1
        if state['spins'] == 3:
            state['ok'] = False              # the signal handler shut the context down
            raise RuntimeError('guard condition is not valid: rcl_shutdown() was called')
    spin_until_shutdown(spin_once, lambda: state['ok'], 0.0)
    assert state['spins'] == 3


def test_an_error_while_the_context_is_up_is_raised():
    def spin_once(_):
        raise RuntimeError('a real failure')
    with pytest.raises(RuntimeError, match='a real failure'):
        spin_until_shutdown(spin_once, lambda: True, 0.0)
