"""The tool's life under repeated use against hand-worked damage maps."""

import math

from lifespan_policy.tool_life import life_from, repeated_use_life
import numpy as np
import pytest


def test_life_by_hand():
    # three executions, three elements: element 1 takes 0.1 + 0.3 + 0.2 = 0.6 in three
    # executions, 0.2 a use on average, the most of any: the tool lasts 1 / 0.2 = 5 uses.
    maps = [[0.01, 0.1, 0.0], [0.02, 0.3, 0.05], [0.0, 0.2, 0.25]]
    out = repeated_use_life(maps)
    assert out['life_executions'] == pytest.approx(5.0)
    assert out['life_worst_element'] == 1 and out['life_trials'] == 3
    # the paper's mean RUL of the same trials: (1/0.1 - 1 + 1/0.3 - 1 + 1/0.25 - 1) / 3
    paper = np.mean([1 / max(m) - 1 for m in maps])
    assert paper == pytest.approx((9 + 7 / 3 + 3) / 3)      # 4.78: a different number
    assert out['life_low'] <= 5.0 <= out['life_high']


def test_a_breaking_execution_counts_by_its_damage():
    # 99 gentle executions (1e-4 each in element 0) and one that breaks element 1 with
    # D = 50: the mean RUL over trials is about 9,900, the tool lasts 1 / 0.5 = 2 uses.
    maps = [[1e-4, 0.0]] * 99 + [[0.0, 50.0]]
    out = repeated_use_life(maps)
    assert out['life_executions'] == pytest.approx(2.0)
    paper = np.mean([1 / max(m) - 1 for m in maps])
    assert paper > 9000
    # capped at 1 (a tool breaks once): element 1 takes 1 / 100 a use, element 0
    # 0.99e-4: the tool lasts 100 uses (one of them breaks it), still far from 9,900
    assert out['life_executions_capped'] == pytest.approx(100.0)


def test_identical_trials_have_a_point_interval_and_refused_ones_are_left_out():
    maps = [[0.1, 0.02]] * 10 + [None, [math.nan, 0.1]]
    out = repeated_use_life(maps, seed=3)
    assert out['life_trials'] == 10
    for key in ('life_executions', 'life_low', 'life_high'):
        assert out[key] == pytest.approx(10, rel=1e-12)


def test_the_interval_against_a_plain_bootstrap():
    rng = np.random.default_rng(7)
    maps = rng.lognormal(-8, 2, size=(40, 6))
    out = repeated_use_life(maps, seed=11, resamples=4000)
    # the same bootstrap written plainly (a loop over resamples)
    picks = np.random.default_rng(11).integers(0, 40, size=(4000, 40))
    lives = [life_from(maps[p]) for p in picks]
    assert out['life_low'] == pytest.approx(np.quantile(lives, 0.05), rel=1e-9)
    assert out['life_high'] == pytest.approx(np.quantile(lives, 0.95), rel=1e-9)
    assert out['life_low'] < out['life_executions'] < out['life_high']


def test_no_maps_and_bad_maps():
    assert repeated_use_life([None])['life_executions'] is None
    assert life_from(np.zeros((3, 2))) == math.inf
    with pytest.raises(ValueError, match='differ'):
        repeated_use_life([[0.1, 0.2], [0.1]])
