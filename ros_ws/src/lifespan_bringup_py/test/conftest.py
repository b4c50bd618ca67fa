"""Fixtures of the lifespan_bringup_py tests."""

import pytest


@pytest.fixture(scope='session')
def fea_cache(tmp_path_factory):
    """One FEA response cache for the session's tests (prepared tools are reused)."""
    return tmp_path_factory.mktemp('fea-cache')
