"""
The trial runner's core: executions until the tool fails, counted so that none is lost.

A trial runs a policy's executions one after another (through ``hardware_node`` or
``sim_node``) and counts the successful ones until the tool is judged broken. Each finished
execution is appended to a JSON-lines log and fsync'ed before the next one starts
(:class:`TrialLog`), so a crash or a power cut loses at most the execution in progress
(which was not counted), and a restarted trial resumes with the next number. A torn last
line (the write that was interrupted) is ignored on reading.

The tool is judged broken (:class:`FailureRule`) by any of:

- the operator's confirmation (``confirm(question) -> bool``, asked after a failed
  execution);
- ``failures_in_row`` task failures in a row;
- a wrench signature drop: the mean peak TCP force of the last ``window`` executions falls
  below ``drop_fraction`` of that of the first ``window`` (a cracked tool pushes softer).

In the sim, ``record(execution) -> dict`` can add each execution to fea_node's damage
ledger (``~/record_execution``): the log then holds the accumulated damage and the
predicted executions left beside the observed count. The ledger is written first, with
the execution's number as its id (a repeated id is not added again), then the log: a
kill between the two repeats the record on resume, which the ledger ignores, so the log
and the ledger agree after any kill.

Not every attempt is an execution. An attempt that returns ``{'event': kind, ...}`` is a
robot fault (``robot_fault``: a protective stop, a force overrun, lost tracking) or a
refused start (``start_refused``: the object not put back, the door not shut). It is
logged on a line of its own (``{"event": ...}``), is neither an execution nor a task
failure, never closes a trial, and is handed to ``recover(event)`` (the operator clears
the fault and the runner calls hardware_node's ``~/clear_fault``, or puts the object
back) before the next attempt. ``max_events_in_row`` events without an execution between
them stop the trial (resumable). A robot fault's loads (the sim gives them: a force stop
after a push) are added to the ledger all the same, under the id ``EVENT_ID_BASE`` plus
the event's number: the tool felt them. With no ``recover`` (``lifespan-trial
--unattended``, for the sim, whose next reset starts afresh) the next attempt follows.

An execution the ledger refuses (``ledger_error``: e.g. the tool file changed under a
running fea_node) is not counted and stops the trial, resumable once the ledger accepts
again: a trial whose damage went unrecorded would never break in the sim.
"""

from dataclasses import asdict, dataclass
import json
import os
import pathlib
from typing import Callable, Dict, List, Optional

import numpy as np


#: Ledger ids of the attempts a robot fault ended (their loads wore the tool): this plus
#: the event's number in the log; executions have ids 1, 2, ...
EVENT_ID_BASE = 1_000_000_000


@dataclass(frozen=True)
class FailureRule:
    """When a trial's tool is judged broken (see the module docstring)."""

    failures_in_row: int = 3
    drop_fraction: float = 0.5
    window: int = 5
    ask_operator: bool = False
    max_executions: int = 10_000
    max_events_in_row: int = 20

    def __post_init__(self):
        if self.failures_in_row < 1 or self.window < 1 or self.max_executions < 1 \
                or self.max_events_in_row < 1:
            raise ValueError('failures_in_row, window, max_executions and '
                             'max_events_in_row must be >= 1')
        if not 0.0 <= self.drop_fraction < 1.0:
            raise ValueError('drop_fraction must be in [0, 1)')

    def broken(self, rows: List[Dict], confirm: Optional[Callable] = None) -> str:
        """Return why the tool is judged broken after ``rows``, or ''."""
        if not rows:
            return ''
        tail = rows[-self.failures_in_row:]
        if len(tail) == self.failures_in_row and not any(r['success'] for r in tail):
            return '%d task failures in a row' % self.failures_in_row
        peaks = [r.get('peak_force_n') for r in rows if r.get('peak_force_n') is not None]
        if self.drop_fraction > 0 and len(peaks) >= 2 * self.window:
            first, last = np.mean(peaks[:self.window]), np.mean(peaks[-self.window:])
            if first > 0 and last < self.drop_fraction * first:
                return 'wrench signature drop: mean peak force %.1f N against %.1f N' % (
                    last, first)
        if self.ask_operator and confirm is not None and not rows[-1]['success']:
            if confirm('execution %d failed: is the tool broken?' % rows[-1]['execution']):
                return 'the operator confirmed the tool is broken'
        return ''


class TrialLog:
    """
    An append-only JSON-lines log of one trial, fsync'ed per execution.

    The first line holds the trial's description; every other line one execution, and the
    last line, once the tool is judged broken, ``{"broken": reason}``. A trial stopped by
    its execution budget gets ``{"stopped": reason}`` and continues when resumed with a
    larger one.
    """

    def __init__(self, path, description: Optional[Dict] = None):
        self.path = pathlib.Path(path)
        self.description, self.rows, self.broken, self.stopped = {}, [], '', ''
        self.events: List[Dict] = []
        if self.path.exists():
            self._read()
            if description is not None and self.description != description:
                raise ValueError('%s belongs to another trial (%s); give another log'
                                 % (self.path, self.description))
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.description = dict(description or {})
            self._append({'trial': self.description})

    def _read(self) -> None:
        lines = self.path.read_text().split('\n')
        for number, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                if number == len(lines) - 1 or all(not x.strip() for x in lines[number + 1:]):
                    break                           # the torn last write: not counted
                raise ValueError('%s: line %d is not JSON' % (self.path, number + 1))
            if 'trial' in entry:
                self.description = entry['trial']
            elif 'broken' in entry:
                self.broken = entry['broken']
            elif 'stopped' in entry:
                self.stopped = entry['stopped']
            elif 'event' in entry:
                self.events.append(entry)
            else:
                self.rows.append(entry)
        # Drop a torn tail so that the next append starts on a fresh line.
        text = self.path.read_text()
        if text and not text.endswith('\n'):
            keep = text[:text.rfind('\n') + 1]
            with open(self.path, 'w') as fh:
                fh.write(keep)
                fh.flush()
                os.fsync(fh.fileno())

    def _append(self, entry: Dict) -> None:
        with open(self.path, 'a') as fh:
            fh.write(json.dumps(entry) + '\n')
            fh.flush()
            os.fsync(fh.fileno())

    def add(self, row: Dict) -> None:
        """Append one finished execution (durably, before returning)."""
        self._append(row)
        self.rows.append(row)

    def event(self, entry: Dict) -> None:
        """Append an attempt that was not an execution (a robot fault, a refused start)."""
        self._append(entry)
        self.events.append(entry)

    def close(self, reason: str) -> None:
        """Record that the tool is judged broken."""
        self._append({'broken': reason})
        self.broken = reason

    def stop(self, reason: str) -> None:
        """Record that the trial stopped before the tool broke (resumable)."""
        self._append({'stopped': reason})
        self.stopped = reason

    @property
    def successes(self) -> int:
        """Return the successful executions so far."""
        return sum(1 for r in self.rows if r['success'])


def run_trial(execute: Callable[[], Dict], log: TrialLog, rule: FailureRule = FailureRule(),
              confirm: Optional[Callable[[str], bool]] = None,
              record: Optional[Callable[..., Dict]] = None,
              progress: Optional[Callable[[str], None]] = None,
              recover: Optional[Callable[[Dict], None]] = None) -> Dict:
    """
    Run executions until the tool is judged broken; return the trial's summary.

    :param execute: runs one attempt; returns at least ``success`` (bool), and may give
        ``peak_force_n``, ``steps``, ``rul`` (its one-execution RUL) and ``history``; or
        ``{'event': 'robot_fault' | 'start_refused', 'message': ...}`` when it was not an
        execution.
    :param record: ``record(history, execution_id)`` adds an execution to the damage
        ledger, returning e.g. ``accumulated_damage`` and ``executions_left``.
    :param recover: called with each event before the next attempt (the operator).
    """
    events_in_row = 0
    while not log.broken:
        why = rule.broken(log.rows, confirm)
        if why:
            log.close(why)
            break
        if len(log.rows) >= rule.max_executions:
            log.stop('max_executions (%d) reached' % rule.max_executions)
            break
        if events_in_row >= rule.max_events_in_row:
            log.stop('%d robot faults or refused starts in a row' % events_in_row)
            break
        result = dict(execute())
        if 'event' in result:
            events_in_row += 1
            result['before_execution'] = len(log.rows) + 1
            history = result.pop('history', None)
            if record is not None and history is not None:
                # A stopped attempt loaded the tool too: its damage goes in the ledger,
                # under an id of its own (resumable like an execution's).
                result.update(record(history, EVENT_ID_BASE + len(log.events) + 1))
            log.event(result)
            if progress is not None:
                progress('%s (not an execution): %s' % (result['event'],
                                                        result.get('message', '')))
            if recover is not None:
                recover(result)
            continue
        events_in_row = 0
        history = result.pop('history', None)
        row = {'execution': len(log.rows) + 1, 'success': bool(result.pop('success'))}
        row.update(result)
        if record is not None and history is not None:
            row.update(record(history, row['execution']))
        if 'ledger_error' in row:   # not counted: its damage would go missing (module doc)
            log.stop('the ledger refused execution %d: %s'
                     % (row['execution'], row['ledger_error']))
            break
        log.add(row)
        if progress is not None:
            progress('execution %d: %s (%d successful so far)' % (
                row['execution'], 'success' if row['success'] else 'failure', log.successes))
    return summary(log)


def summary(log: TrialLog) -> Dict:
    """Return the trial's figures: executions, successes to failure, reason, predictions."""
    last = log.rows[-1] if log.rows else {}
    kinds = [e.get('event') for e in log.events]
    return {'trial': log.description, 'executions': len(log.rows),
            'successful_executions': log.successes, 'broken': log.broken,
            'robot_faults': kinds.count('robot_fault'),
            'refused_starts': kinds.count('start_refused'),
            'stopped': '' if log.broken else log.stopped,
            'predicted_executions_left': last.get('executions_left'),
            'accumulated_damage': last.get('accumulated_damage')}


def report(summaries: List[Dict], tool_loader=None) -> str:
    """
    Return a markdown table like the paper's real-world one: executions to failure.

    For the trials whose tool broke with a damage ledger, it also gives the damage the
    ledger summed (Miner's rule: 1 at failure) and the Basquin coefficient a that would
    have made it 1 (:mod:`lifespan_fea.calibrate`; geometric mean over the trials, with
    the spread in dex). ``tool_loader(tool) -> Tool`` gives the tool file's a (default
    :func:`lifespan_tools.tool.load_tool`).
    """
    groups = {}
    for s in summaries:
        d = s['trial']
        groups.setdefault((d.get('task', '?'), d.get('tool', '?'), d.get('method', '?')),
                          []).append(s)
    lines = ['| task | tool | method | trials | executions to failure (mean ± sample sd) | '
             'predicted (ledger) | '
             'summed damage at failure | a for D = 1 |',
             '|---|---|---|---|---|---|---|---|']
    for (task, tool, method), ss in sorted(groups.items()):
        counts = [s['successful_executions'] for s in ss]
        pred = [s['successful_executions'] + s['predicted_executions_left'] for s in ss
                if s.get('predicted_executions_left') is not None]
        damage, fitted = _failure_damage(tool, ss, tool_loader)
        lines.append('| %s | %s | %s | %d | %.1f ± %.1f | %s | %s | %s |' % (
            task, tool, method, len(ss), np.mean(counts), _sample_sd(counts),
            '%.3g' % np.mean(pred) if pred else '–', damage, fitted))
    return '\n'.join(lines)


def _failure_damage(tool: str, summaries: List[Dict], tool_loader):
    """Cells of the damage at failure and the fitted a (geometric mean ± dex), or '–'."""
    broken = [s for s in summaries if s['broken'] and s.get('accumulated_damage')]
    if not broken:
        return '–', '–'
    from lifespan_fea.calibrate import FailedTrial, fitted_a
    from lifespan_tools.tool import load_tool
    try:
        material = (tool_loader or load_tool)(tool).material
    except (OSError, ValueError) as exc:
        return '%.3g' % np.mean([s['accumulated_damage'] for s in broken]), \
            '– (%s)' % exc
    trials = [FailedTrial(s['executions'], float(s['accumulated_damage']),
                          material.basquin_a, material.basquin_b) for s in broken]
    a, spread = fitted_a(trials)
    damage = [t.damage for t in trials]
    return ('%.3g ± %.2g' % (np.mean(damage), _sample_sd(damage)),
            '%.3g (± %.2f dex)' % (a, spread))


def _sample_sd(values) -> float:
    """Return the sample standard deviation (n - 1: a few trials of a tool), 0 for one."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def describe(**fields) -> Dict:
    """Return a trial description (the first log line) from keyword fields."""
    return {k: (asdict(v) if hasattr(v, '__dataclass_fields__') else v)
            for k, v in sorted(fields.items())}
