"""
Cumulative damage of one physical tool over repeated executions, in a ledger file.

The hardware trial runner executes a task again and again with the same tool until it
breaks. Each execution's per-element Miner damage adds up (Miner's rule is linear), so the
ledger keeps the accumulated damage map and predicts the executions left at the mean
damage per execution so far:

    left = min_i (1 - D_acc,i) / mean_i,   the weakest element being the argmin.

The file is JSON, written atomically (``lifespan_tools.atomic.atomic_write``), so a crash
mid-write leaves the previous state intact. It records the tool's content hash and the
mesh, and refuses to mix in executions of a different tool or mesh.
"""

from dataclasses import dataclass
import json
import math
import pathlib
import time
from typing import Optional

from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_tools.atomic import atomic_write
from lifespan_tools.history import LoadHistory
import numpy as np

LEDGER_VERSION = 1


class LedgerError(ValueError):
    """A ledger that does not belong to this tool and mesh, or cannot be read."""


@dataclass(frozen=True)
class LedgerState:
    """
    What the ledger knows after an execution.

    :param executions: executions recorded (this one included).
    :param episode_rul: RUL under the last execution alone.
    :param accumulated_damage: accumulated damage of the weakest element (the one that
        fails first at the mean rate).
    :param max_accumulated_damage: largest accumulated damage of any element.
    :param executions_left: predicted executions left (inf if nothing was damaged).
    :param weakest_element: index of the weakest element (-1 if none).
    :param weakest_point: its stress point (x, y), tool frame, m.
    :param broken: True once some element's accumulated damage reaches 1.
    """

    executions: int
    episode_rul: float
    accumulated_damage: float
    max_accumulated_damage: float
    executions_left: float
    weakest_element: int
    weakest_point: tuple
    broken: bool


class DamageLedger:
    """
    Accumulated damage of one physical tool, persisted at ``path``.

    :param path: the ledger file (created on the first record).
    :param model: the prepared tool model that evaluates each execution.
    """

    def __init__(self, path: pathlib.Path, model: ToolModel):
        self.path = pathlib.Path(path)
        self.model = model
        n_e = model.mesh.n_elements
        self.executions = 0
        self.accumulated = np.zeros(n_e)
        self.log: list = []
        if self.path.exists():
            self._load()
        elif len(self.accumulated) == 0:
            raise LedgerError('the tool mesh has no elements')

    def _identity(self) -> dict:
        cfg = self.model.config
        return {'tool': self.model.tool.name, 'tool_hash': self.model.tool.content_hash,
                'mesh': cfg.mesh.key(), 'n_elements': self.model.mesh.n_elements,
                'measure': cfg.measure,
                'conditioning': '%s/%g/%g' % (cfg.conditioning.mode, self.model.cutoff_hz,
                                              cfg.conditioning.resample_hz)}

    def _load(self) -> None:
        try:
            doc = json.loads(self.path.read_text())
        except (OSError, ValueError) as exc:      # UnicodeDecodeError is a ValueError
            raise LedgerError('%s: cannot read the ledger: %s' % (self.path, exc)) from exc
        if not isinstance(doc, dict):
            raise LedgerError('%s: not a ledger (a JSON object is expected, got %s)'
                              % (self.path, type(doc).__name__))
        ident = self._identity()
        for key, value in ident.items():
            if doc.get(key) != value:
                raise LedgerError('%s: ledger belongs to %s=%r, not %r'
                                  % (self.path, key, doc.get(key), value))
        executions, log = doc.get('executions'), doc.get('log', [])
        if isinstance(executions, bool) or not isinstance(executions, int) or executions < 0:
            raise LedgerError('%s: executions must be a count >= 0, got %r'
                              % (self.path, executions))
        if not isinstance(log, list):
            raise LedgerError('%s: log must be a list' % self.path)
        try:
            acc = np.asarray(doc.get('accumulated_damage'), dtype=float)
        except (TypeError, ValueError) as exc:
            raise LedgerError('%s: accumulated damage is malformed: %s'
                              % (self.path, exc)) from exc
        if acc.shape != self.accumulated.shape or not np.all(np.isfinite(acc)) \
                or np.any(acc < 0):
            raise LedgerError('%s: accumulated damage is malformed' % self.path)
        self.accumulated = acc
        self.executions = executions
        self.log = list(log)

    def recorded(self, execution_id: int) -> bool:
        """Return whether an execution with this id (> 0) is in the ledger."""
        return execution_id > 0 and any(e.get('execution_id') == execution_id
                                        for e in self.log)

    def record(self, history: LoadHistory, note: Optional[str] = None,
               execution_id: int = 0) -> LedgerState:
        """
        Add one execution's damage and persist the ledger atomically.

        :param execution_id: > 0: the caller's execution number, kept in the log; an id
            already there is not added again (:meth:`recorded`; the state is returned as
            it is), so a caller that repeats a record after a crash counts it once.
        """
        if self.recorded(execution_id):
            return self.state()
        if history.n_samples < 2:                # nothing sensed: counted, no damage
            return self._append(np.zeros_like(self.accumulated), math.inf, 0.0,
                                note or 'no loads in the history: recorded with zero damage',
                                execution_id)
        result = estimate_rul(self.model, history, full_map=True)
        damage = result.element_damage
        if damage is None or not np.all(np.isfinite(damage)):
            raise LedgerError('the execution produced a non-finite damage map')
        return self._append(damage, result.rul, result.max_damage, note, execution_id)

    def _append(self, damage: np.ndarray, episode_rul: float, max_damage: float,
                note: Optional[str], execution_id: int) -> LedgerState:
        accumulated = self.accumulated + damage
        executions = self.executions + 1
        state = self._state(accumulated, executions, episode_rul)
        entry = {'execution': executions, 'wall_time': time.time(),
                 'episode_rul': _finite_or_none(episode_rul),
                 'episode_max_damage': float(max_damage),
                 'executions_left': _finite_or_none(state.executions_left)}
        if note:
            entry['note'] = note
        if execution_id > 0:
            entry['execution_id'] = int(execution_id)
        doc = dict(self._identity(), version=LEDGER_VERSION, executions=executions,
                   accumulated_damage=accumulated.tolist(), log=self.log + [entry])
        atomic_write(self.path, json.dumps(doc))
        self.accumulated, self.executions, self.log = accumulated, executions, doc['log']
        return state

    def state(self) -> LedgerState:
        """Return the ledger's current prediction (no new execution)."""
        return self._state(self.accumulated, self.executions, math.nan)

    def _state(self, accumulated: np.ndarray, executions: int, episode_rul: float):
        mean = accumulated / max(executions, 1)
        with np.errstate(divide='ignore', invalid='ignore'):
            left = np.where(mean > 0, (1.0 - accumulated) / np.where(mean > 0, mean, 1.0),
                            math.inf)
        left = np.maximum(left, 0.0)
        weakest = int(np.argmin(left)) if np.any(mean > 0) else -1
        point = tuple(float(v) for v in self.model.stress_points[weakest]) \
            if weakest >= 0 else (0.0, 0.0)
        return LedgerState(
            executions=executions, episode_rul=float(episode_rul),
            accumulated_damage=float(accumulated[weakest]) if weakest >= 0 else 0.0,
            max_accumulated_damage=float(accumulated.max()) if len(accumulated) else 0.0,
            executions_left=float(left[weakest]) if weakest >= 0 else math.inf,
            weakest_element=weakest, weakest_point=point,
            broken=bool(np.any(accumulated >= 1.0)))


def _finite_or_none(x: float):
    return float(x) if math.isfinite(x) else None
