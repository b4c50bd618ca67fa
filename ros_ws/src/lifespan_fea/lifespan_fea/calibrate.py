"""
The Basquin curve calibrated from tools that broke.

Miner's rule says a tool fails when its summed damage reaches 1. A trial that ran a tool to
failure while its damage ledger summed each execution's damage D_k (under the curve
N = a S^-b of the tool file) tells how far that curve is off: damage is proportional to
1 / a, so the coefficient that would have summed to exactly 1 is

    a_fit = a D_sum.

One load level fixes a only (b stays the file's). Trials at two or more load levels (two
tools, or the same tool used two ways) also fix b, by least squares on log N: each trial's
equivalent constant-amplitude range S_eq = (a D_sum / N)^(1/b) is the one range that,
repeated once per execution, gives the ledger's damage per execution; then
log N = log a_fit - b_fit log S_eq over the trials. S_eq is computed with the file's b, so
a b far from it is an approximation (a ledger keeps damage, not the cycles' ranges).
"""

from dataclasses import dataclass
import json
import math
import pathlib
from typing import List, Sequence

import numpy as np

#: Equivalent ranges closer than this ratio count as one load level.
LEVEL_RATIO = 1.2


@dataclass(frozen=True)
class FailedTrial:
    """
    One tool run to failure.

    :param executions: executions it lasted (the last one counted, as the trial log).
    :param damage: the Miner damage the ledger summed over them, under (a, b).
    :param basquin_a: the tool file's a; ``basquin_b`` its b.
    :param label: what to call it in a report (tool, method, trial log).
    :param tool: the tool it was (built-in id or tool file path).
    """

    executions: int
    damage: float
    basquin_a: float
    basquin_b: float
    label: str = ''
    tool: str = ''

    def __post_init__(self):
        if isinstance(self.executions, bool) or not isinstance(self.executions, int) \
                or self.executions < 1:
            raise ValueError('%s: executions must be an integer >= 1, got %r'
                             % (self.label or 'trial', self.executions))
        for name in ('damage', 'basquin_a', 'basquin_b'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not (0.0 < value < math.inf):
                raise ValueError('%s: %s must be a finite number > 0, got %r'
                                 % (self.label or 'trial', name, value))

    @property
    def fitted_a(self) -> float:
        """Return the coefficient a under which the summed damage would have been 1."""
        return self.basquin_a * self.damage

    @property
    def equivalent_range(self) -> float:
        """Return S_eq (Pa): one range per execution that gives the ledger's damage."""
        return (self.basquin_a * self.damage / self.executions) ** (1.0 / self.basquin_b)


@dataclass(frozen=True)
class Calibration:
    """A fitted curve N = a S^-b, with the spread of the trials around it."""

    basquin_a: float
    basquin_b: float
    b_fitted: bool
    #: standard deviation of log10 of the per-trial a (at the fitted b), dex.
    spread_dex: float
    trials: int
    levels: int


def load_levels(trials: Sequence[FailedTrial]) -> int:
    """Return how many distinct load levels (equivalent ranges) the trials span."""
    ranges = sorted(t.equivalent_range for t in trials)
    levels, last = 0, None
    for s in ranges:
        if last is None or s > LEVEL_RATIO * last:
            levels, last = levels + 1, s
    return levels


def fitted_a(trials: Sequence[FailedTrial]):
    """Return ``(a, spread_dex)``: the geometric mean of the trials' a and its spread."""
    log_a = np.log10([t.fitted_a for t in trials])
    return float(10 ** log_a.mean()), float(log_a.std())


def calibrate(trials: Sequence[FailedTrial]) -> Calibration:
    """
    Fit a (and b, over two or more load levels) to tools that broke.

    One level: a is the geometric mean of the trials' ``fitted_a``, b the file's (the
    trials must share it). More: least squares of log10 N on log10 S_eq.
    """
    trials = list(trials)
    if not trials:
        raise ValueError('no failed trials to calibrate from')
    bs = {t.basquin_b for t in trials}
    if len(bs) != 1:
        raise ValueError('the trials were summed under different exponents b %s: '
                         'calibrate each material apart' % sorted(bs))
    b0 = bs.pop()
    levels = load_levels(trials)
    if levels < 2:
        a, spread = fitted_a(trials)
        return Calibration(a, b0, False, spread, len(trials), levels)
    log_s = np.log10([t.equivalent_range for t in trials])
    log_n = np.log10([t.executions for t in trials])
    slope, intercept = np.polyfit(log_s, log_n, 1)
    b = -float(slope)
    if not b > 0:
        raise ValueError('the trials give a curve that does not fall with the stress range '
                         '(b = %.3g): more executions at the higher load level' % b)
    residual = log_n - (intercept + slope * log_s)
    return Calibration(float(10 ** intercept), b, True, float(residual.std()), len(trials),
                       levels)


def materials_text(name: str, base, calibration: Calibration, sources: List[str]) -> str:
    """Return a materials YAML with ``base`` (a Material) under ``name``, a and b fitted."""
    lines = ['# Calibrated by lifespan-fea calibrate from %d tool(s) run to failure '
             '(%d load level(s)):' % (calibration.trials, calibration.levels)]
    lines += ['#   %s' % s for s in sources]
    lines.append('# a fitted%s; spread of the trials %.2f dex.' % (
        ' and b fitted by least squares on log N' if calibration.b_fitted
        else ' (b kept: one load level)', calibration.spread_dex))
    lines.append('%s:' % name)
    values = {'youngs_modulus_pa': base.youngs_modulus_pa,
              'poissons_ratio': base.poissons_ratio, 'density_kg_m3': base.density_kg_m3,
              'basquin_a': calibration.basquin_a, 'basquin_b': calibration.basquin_b}
    for key in ('ultimate_strength_pa', 'endurance_limit_pa'):
        value = getattr(base, key, None)
        if value:
            values[key] = value
    lines += ['  %s: %r' % (k, float(v)) for k, v in values.items()]
    return '\n'.join(lines) + '\n'


def read_trial_log(path, tool_loader) -> FailedTrial:
    """
    Return the :class:`FailedTrial` of a ``lifespan-trial`` log whose tool broke.

    The log is JSON lines: a ``{"trial": {...}}`` description (with ``tool``), one line per
    execution (the ledger's ``accumulated_damage`` on each), and ``{"broken": reason}``.
    Every execution loads the tool, so all of them count, failed ones too.

    :param tool_loader: ``tool_loader(tool) -> Tool``, for the file's (a, b).
    """
    description, rows, broken = _read_log(path)
    if not broken:
        raise ValueError('%s: the tool did not break in this trial (no "broken" line)' % path)
    return _trial(path, description, len(rows), _damage(path, rows), tool_loader, '')


def anchored_trial(path, tool_loader, executions: int) -> FailedTrial:
    """
    Return the :class:`FailedTrial` of a log whose tool is known to break after ``executions``.

    For an anchor measured elsewhere: e.g. the paper's real tool broke after 844
    executions, and this log holds the sim's damage ledger over some executions of the
    same policy. The damage at failure is the log's mean damage per execution times
    ``executions`` (the log may be shorter or longer than that; it need not have broken).
    """
    if isinstance(executions, bool) or not isinstance(executions, int) or executions < 1:
        raise ValueError('executions must be an integer >= 1, got %r' % (executions,))
    description, rows, _ = _read_log(path)
    damage = _damage(path, rows) / len(rows) * executions
    return _trial(path, description, executions, damage, tool_loader,
                  ' (broke after %d elsewhere)' % executions)


def _read_log(path):
    """Return (description, execution rows, broken reason) of a trial log."""
    description, rows, broken = {}, [], ''
    lines = [line for line in pathlib.Path(path).read_text().split('\n') if line.strip()]
    for number, line in enumerate(lines):
        try:
            entry = json.loads(line)
        except ValueError:
            if number == len(lines) - 1:
                break                               # a torn last write
            raise ValueError('%s: line %d is not JSON' % (path, number + 1)) from None
        if 'trial' in entry:
            description = entry['trial']
        elif 'broken' in entry:
            broken = entry['broken']
        elif 'execution' in entry:
            rows.append(entry)
    return description, rows, broken


def _damage(path, rows) -> float:
    """Return the ledger's accumulated damage after the log's last execution."""
    damage = rows[-1].get('accumulated_damage') if rows else None
    if damage is None:
        raise ValueError('%s: no accumulated damage in the log: run the trial with the '
                         "damage ledger (fea_node's record_execution)" % path)
    return float(damage)


def _trial(path, description, executions, damage, tool_loader, note) -> FailedTrial:
    tool = description.get('tool', 'tool1')
    material = tool_loader(tool).material
    label = '%s %s %s%s' % (tool, description.get('method', '?'), pathlib.Path(path).name,
                            note)
    return FailedTrial(executions, damage, material.basquin_a, material.basquin_b, label,
                       tool)
