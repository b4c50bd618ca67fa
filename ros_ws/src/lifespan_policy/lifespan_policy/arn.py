"""
Adaptive Reward Normalization (ARN): the paper's life reward, normalised by recent RULs.

Paper, "Adaptive Reward Normalization" and "Smoothing Normalization Updates":

- after each *successful* episode its RUL eta joins the lifespan buffer D_eta (the last
  500);
- the raw bounds are percentiles of D_eta: eta_upper = P(100 - beta), eta_lower = P(beta),
  beta = 5 (eq. percentile_bound);
- the bounds in use are smoothed by an exponential moving average after *every* episode
  (the paper's text and Algorithm 1), eta^e = alpha_s * eta_hat + (1 - alpha_s) *
  eta^(e-1), alpha_s = 0.2 (eq. smooth_bound): after a failed episode D_eta is unchanged,
  so eta_hat is the same percentiles as before and the bounds take one more step towards
  them (they stay where they are only once they have reached them); the first update
  takes the raw bounds as they are (eta^(-1) is not defined), and before any successful
  episode there are no bounds to move;
- R_life = 1{success} * (eta - eta_lower) / (eta_upper - eta_lower), unclipped (the
  paper's linear form, ``mode='linear'``).

RULs here span decades (docs/fea/signal_noise.md): with linear bounds most episodes score
near 0 and the top 5% above 1 without limit. ``mode='log'`` normalises log10 eta between
log10 bounds and clips to [0, 1]. ``invert=True`` gives 1 - normalised value, for
quantities to be minimised (the torque baseline).

``update()`` is apart from ``normalize()``: rewards are recomputed at sampling time with
the bounds of the moment. ``training = False`` freezes the state (evaluation).
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Any, Dict, Optional

import numpy as np

MODES = ('linear', 'log')


@dataclass(frozen=True)
class ArnConfig:
    """
    The normaliser's parameters (paper's table: capacity 500, beta 5, alpha_s 0.2).

    :param capacity: successful episodes kept in the lifespan buffer.
    :param beta: percentile factor; the bounds are the beta-th and (100 - beta)-th.
    :param alpha_s: EMA factor of the bound updates, in (0, 1].
    :param mode: ``'linear'`` (the paper) or ``'log'`` (log10, clipped to [0, 1]).
    :param invert: reward 1 - normalised value (for a quantity to minimise).
    """

    capacity: int = 500
    beta: float = 5.0
    alpha_s: float = 0.2
    mode: str = 'linear'
    invert: bool = False

    def __post_init__(self):
        if isinstance(self.capacity, bool) or not isinstance(self.capacity, int) \
                or self.capacity < 1:
            raise ValueError('capacity must be an integer >= 1')
        if not 0.0 <= self.beta < 50.0:
            raise ValueError('beta must lie in [0, 50)')
        if not 0.0 < self.alpha_s <= 1.0:
            raise ValueError('alpha_s must lie in (0, 1]')
        if self.mode not in MODES:
            raise ValueError('mode must be one of %s, got %r' % (MODES, self.mode))


class AdaptiveRewardNormalizer:
    """
    Percentile bounds over recent values, EMA-smoothed; see the module docstring.

    :param config: validated parameters.
    """

    def __init__(self, config: ArnConfig = ArnConfig()):
        self.config = config
        self.history: deque = deque(maxlen=config.capacity)
        self.lower: Optional[float] = None
        self.upper: Optional[float] = None
        self.updates = 0
        self.training = True

    def _transform(self, values: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        if self.config.mode == 'log':
            with np.errstate(divide='ignore', invalid='ignore'):
                return np.log10(np.where(v > 0, v, np.nan))
        return v

    def update(self, value: float) -> None:
        """Add one successful episode's value and move the bounds (eqs. 2 and 3)."""
        self.end_episode(value)

    def end_episode(self, value: Optional[float] = None) -> None:
        """
        Close one episode and take the bounds' EMA step (every episode).

        A successful episode's value (``value`` given) joins D_eta first; the bounds then
        step towards the percentiles of D_eta.
        """
        if not self.training:
            return
        if value is not None:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError('ARN got a non-finite value %r' % value)
            self.history.append(value)
        if not self.history:
            return
        data = self._transform(np.array(self.history))
        data = data[np.isfinite(data)]
        if len(data) == 0:
            return
        lo = float(np.percentile(data, self.config.beta))
        hi = float(np.percentile(data, 100.0 - self.config.beta))
        a = self.config.alpha_s
        if self.lower is None:
            self.lower, self.upper = lo, hi
        else:
            self.lower = a * lo + (1.0 - a) * self.lower
            self.upper = a * hi + (1.0 - a) * self.upper
        self.updates += 1

    def normalize(self, values) -> np.ndarray:
        """
        Return the normalised reward of ``values`` with the current bounds (no update).

        0 before the first update and where the bounds coincide.
        """
        v = self._transform(values)
        out = np.zeros(np.shape(v))
        if self.lower is None or not self.upper > self.lower:
            return out
        out = (v - self.lower) / (self.upper - self.lower)
        if self.config.mode == 'log':
            out = np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)
        return 1.0 - out if self.config.invert else out

    def state_dict(self) -> Dict[str, Any]:
        """Return everything needed to resume: the buffer, the bounds, the counter."""
        return {'history': list(self.history), 'lower': self.lower, 'upper': self.upper,
                'updates': self.updates, 'config': dict(self.config.__dict__)}

    def load_state_dict(self, state: Dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (the configs must match)."""
        if state['config'] != dict(self.config.__dict__):
            raise ValueError('ARN state of another config: %r' % state['config'])
        self.history = deque(state['history'], maxlen=self.config.capacity)
        self.lower, self.upper = state['lower'], state['upper']
        self.updates = int(state['updates'])
