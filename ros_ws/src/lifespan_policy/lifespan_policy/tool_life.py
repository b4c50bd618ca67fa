"""
A tool's life under repeated use: how many executions it survives, from trials' damage.

A tool used again and again dies from the damage its executions add up to (Miner's rule
over executions). With D_ie the damage of execution e in element i, the executions drawn
from a policy's trials in turn break the tool after

    L = 1 / max_i mean_e D_ie

executions: element i accumulates mean_e D_ie per execution on average, and fails when
its sum reaches 1. Every trial counts, failed ones included (a failed execution wears the
tool too). The paper's figure, the mean over trials of RUL_e = 1 / max_i D_ie - 1, is
another number: dominated by the gentlest trials, it counts a trial that breaks the tool
as an RUL near 0 however much it breaks it, and it takes each trial's worst element on
its own, where a tool has one set of elements for all its executions.

**Damage beyond 1.** One execution's D_ie may exceed 1 (the tool would break within it,
and more than once over). A tool breaks only once, so :func:`repeated_use_life` also gives
L with each D_ie capped at 1 (``life_executions_capped``): the same wherever no single
execution breaks the tool, and never shorter.

The 90% interval is a bootstrap over trials (resampling whole trials, so each element's
damage keeps its correlation with the others'); its percentiles are of L itself.
"""

from typing import Dict, Optional, Sequence

import numpy as np

#: Bootstrap resamples and the interval's coverage.
BOOTSTRAP = 2000
LEVEL = 0.90


def life_from(damage: np.ndarray) -> float:
    """Return L = 1 / max_i mean_e D_ie of a (trials, elements) damage array (inf: none)."""
    worst = float(np.max(np.mean(damage, axis=0))) if damage.size else 0.0
    return 1.0 / worst if worst > 0 else float('inf')


def repeated_use_life(damage_maps: Sequence[Optional[Sequence[float]]], seed: int = 0,
                      resamples: int = BOOTSTRAP, level: float = LEVEL) -> Dict:
    """
    Return L, its bootstrap interval and the capped L of trials' element damage maps.

    :param damage_maps: one map per trial (element damage of that execution); None or a
        map with a non-finite value (a refused RUL) is left out and counted.
    :param seed: the bootstrap's generator seed (the same maps give the same interval).
    :returns: ``life_executions`` (L), ``life_low`` / ``life_high`` (the interval),
        ``life_executions_capped`` (each D_ie at most 1), ``life_worst_element`` (its
        index) and ``life_trials`` (the trials counted); None figures without any map.
    """
    if resamples < 1 or not (0.0 < level < 1.0):
        raise ValueError('resamples must be >= 1 and level in (0, 1)')
    kept = [np.asarray(d, dtype=float) for d in damage_maps
            if d is not None and np.all(np.isfinite(np.asarray(d, dtype=float)))]
    if not kept:
        return {'life_executions': None, 'life_low': None, 'life_high': None,
                'life_executions_capped': None, 'life_worst_element': None,
                'life_trials': 0}
    if len({d.shape for d in kept}) != 1:
        raise ValueError('the damage maps differ in length (another mesh?)')
    damage = np.stack(kept)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(damage), size=(resamples, len(damage)))
    # mean over a resample's trials, element by element, through counts (trials x 1 each)
    counts = np.zeros((resamples, len(damage)))
    np.add.at(counts, (np.repeat(np.arange(resamples), len(damage)), picks.ravel()), 1.0)
    worst = np.max(counts @ damage, axis=1) / len(damage)
    with np.errstate(divide='ignore'):
        lives = np.where(worst > 0, 1.0 / worst, np.inf)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(lives, [tail, 1.0 - tail])
    return {'life_executions': life_from(damage), 'life_low': float(low),
            'life_high': float(high),
            'life_executions_capped': life_from(np.minimum(damage, 1.0)),
            'life_worst_element': int(np.argmax(np.mean(damage, axis=0))),
            'life_trials': len(damage)}
