"""Fixtures shared by the lifespan_fea tests: prepared tool models, cached per session."""

import numpy as np
import pytest


@pytest.fixture(scope='session')
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp('fea-cache')


@pytest.fixture(scope='session')
def tool1_model(cache_dir):
    from lifespan_fea.rul import ToolModel
    return ToolModel.from_id('tool1', cache_dir=cache_dir)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)
