"""Fixtures of the lifespan_sim tests."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


@pytest.fixture(scope='session')
def fea_cache(tmp_path_factory):
    """One FEA response cache for the session's tests (prepared tools are reused)."""
    return tmp_path_factory.mktemp('fea-cache')
