"""
Fatigue damage: Basquin's S-N curve, Miner's rule and the remaining useful life.

Paper, "Lifespan Estimation": N = a (delta_sigma)^(-b) (Basquin), D_i = sum_k n_ik / N_ik
(Miner), eta_i = 1 / D_i - 1 (element RUL) and eta* = min_i eta_i (tool RUL).

:func:`max_damage` finds the weakest element exactly while running rainflow on few
elements. Rainflow conserves total variation (every full cycle of range r uses 2r of it,
every half cycle r), so sum_k n_k r_k = TV / 2 and, with r_k <= max - min,

    D_i <= (max_i - min_i)^(b - 1) * TV_i / (2 a).

Elements are visited by decreasing bound, and the search stops once the bound falls below
the largest damage found: the maximum is exact, not approximate.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from lifespan_fea.rainflow_count import cycle_arrays
from lifespan_tools.tool import Material
import numpy as np


@dataclass(frozen=True)
class DamageConfig:
    """
    Options of the damage model; both corrections are off by default, as in the paper.

    :param goodman: apply the Goodman mean-stress correction,
        r_eq = r / (1 - sigma_mean / sigma_u), with the material's ultimate strength.
    :param endurance_limit_pa: cycles with a stress range at or below this do no damage.
        ``None`` uses the material's value (0 in the shipped file: no limit). ASA has no
        endurance limit, and an infinite RUL would break ARN's percentiles.
    :param hysteresis_gate: excursions smaller than this fraction of an element's stress
        range are not counted (a guard against numerical ripple; their damage share is at
        most (gate)^b per cycle, 2.6e-14 at 2% and b = 8). It cannot stand in for the load
        conditioning: contact chatter reaches 100% of the mean load.
    """

    goodman: bool = False
    endurance_limit_pa: Optional[float] = None
    hysteresis_gate: float = 0.02

    def __post_init__(self):
        if not isinstance(self.goodman, bool):
            raise ValueError('goodman must be a bool')
        if self.endurance_limit_pa is not None and not (
                isinstance(self.endurance_limit_pa, (int, float))
                and 0 <= self.endurance_limit_pa < math.inf):
            raise ValueError('endurance_limit_pa must be None or a finite number >= 0')
        if isinstance(self.hysteresis_gate, bool) or not isinstance(
                self.hysteresis_gate, (int, float)) or not 0.0 <= self.hysteresis_gate <= 0.2:
            raise ValueError('hysteresis_gate must lie in [0, 0.2] (a fraction of the range)')


#: The RUL reported for a history that does no damage (1/D - 1 is infinite): fea_node's
#: ``rul_cap`` default, the learner's and the evaluation's.
RUL_CAP = 1e12


def cycles_to_failure(stress_range_pa: np.ndarray, material: Material) -> np.ndarray:
    """
    Basquin: N = a * r^(-b) (inf for a zero range).

    Evaluated in logs, N = exp(ln a - b ln r), so a large exponent (b = 8, a = 1e62) neither
    overflows in r^b nor loses digits; N beyond the float range is inf (a damage below
    1e-308 per cycle).
    """
    r = np.asarray(stress_range_pa, dtype=float)
    with np.errstate(divide='ignore', over='ignore'):
        return np.exp(math.log(material.basquin_a) - material.basquin_b * np.log(r))


def cycle_damage(ranges: np.ndarray, means: np.ndarray, counts: np.ndarray,
                 material: Material, config: DamageConfig = DamageConfig()) -> float:
    """Miner's sum D = sum_k n_k / N(r_k) for one element's rainflow cycles."""
    r = np.asarray(ranges, dtype=float)
    if config.goodman:
        ratio = np.asarray(means, dtype=float) / material.ultimate_strength_pa
        with np.errstate(divide='ignore'):
            r = np.where(ratio < 1.0, r / (1.0 - np.minimum(ratio, 1.0)), math.inf)
    limit = _endurance(material, config)
    r = np.where(r > limit, r, 0.0)
    return float(np.sum(counts / cycles_to_failure(r, material)))


def element_damage(series: np.ndarray, material: Material,
                   config: DamageConfig = DamageConfig()) -> float:
    """Miner damage of one element's stress series (rainflow, then Basquin and Miner)."""
    series = np.asarray(series, dtype=float)
    gate = config.hysteresis_gate * float(series.max() - series.min()) if len(series) else 0.0
    return cycle_damage(*cycle_arrays(series, gate), material, config)


def rul_from_damage(damage: np.ndarray) -> np.ndarray:
    """Element RUL eta = 1/D - 1 (executions left; +inf where D = 0)."""
    d = np.asarray(damage, dtype=float)
    with np.errstate(divide='ignore'):
        return np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0) - 1.0, math.inf)


def _endurance(material: Material, config: DamageConfig) -> float:
    if config.endurance_limit_pa is not None:
        return float(config.endurance_limit_pa)
    return float(material.endurance_limit_pa)


def damage_bounds(history: np.ndarray, material: Material,
                  config: DamageConfig = DamageConfig()) -> np.ndarray:
    """Upper bounds on each element's damage, history (T, E) -> (E,) (see module doc)."""
    hi = history.max(axis=0)
    tv = np.abs(np.diff(history, axis=0)).sum(axis=0)
    return bound_from_extent(hi, hi - history.min(axis=0), tv, material, config)


def bound_from_extent(hi: np.ndarray, rng: np.ndarray, tv: np.ndarray, material: Material,
                      config: DamageConfig = DamageConfig()) -> np.ndarray:
    """
    Damage bound from upper bounds on an element's series maximum, range and variation.

    D <= rng^(b-1) TV / (2a); with Goodman, ranges and TV are scaled by the largest
    correction any cycle can get, 1 / (1 - hi / sigma_u).
    """
    b = material.basquin_b
    if config.goodman:
        # The mean of any cycle is at most the series maximum.
        ratio = hi / material.ultimate_strength_pa
        with np.errstate(divide='ignore'):
            rng = np.where(ratio < 1.0, rng / (1.0 - np.minimum(ratio, 1.0)), math.inf)
            tv = np.where(ratio < 1.0, tv / (1.0 - np.minimum(ratio, 1.0)), math.inf)
    rng = np.where(rng > _endurance(material, config), rng, 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        log_bound = ((b - 1.0) * np.log(rng) + np.log(tv) - math.log(2.0 * material.basquin_a))
        bound = np.exp(log_bound)
    bound = np.where((rng > 0) & (tv > 0), bound, 0.0)
    # A hair of slack keeps the bound safe against the rounding of logs and sums.
    return bound * (1.0 + 1e-9)


def max_damage(history: np.ndarray, material: Material,
               config: DamageConfig = DamageConfig(), best: float = 0.0,
               ) -> Tuple[float, int, int]:
    """
    Exact maximum element damage of a stress history (T, E): (D_max, element, n_rainflow).

    Runs rainflow only on elements whose bound could beat the best damage found so far
    (``best``: a damage already known elsewhere; elements that cannot beat it are skipped).
    Element -1 is returned when no element beats ``best``.
    """
    bounds = damage_bounds(history, material, config)
    order = np.argsort(-bounds, kind='stable')
    best_e, visited = -1, 0
    for e in order:
        if bounds[e] <= best or bounds[e] == 0.0:
            break
        d = element_damage(history[:, e], material, config)
        visited += 1
        if d > best:
            best, best_e = d, int(e)
    return best, best_e, visited


def all_damage(history: np.ndarray, material: Material,
               config: DamageConfig = DamageConfig()) -> np.ndarray:
    """Damage of every element of a stress history (T, E) -> (E,)."""
    bounds = damage_bounds(history, material, config)
    out = np.zeros(history.shape[1])
    for e in np.nonzero(bounds > 0)[0]:
        out[e] = element_damage(history[:, e], material, config)
    return out
