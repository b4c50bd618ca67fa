"""
How the tool's RUL depends on the physics rate, raw and with window-averaged loads.

Tool1's scripted strategies of both tasks run at several physics rates (same control
period, seed 0); the one-episode RUL is computed from the raw substep loads and from
loads averaged over windows (``ToolTaskEnv.load_history(window_s)``). A RUL that moves
with the physics rate measures the contact solver, not the episode (docs/results/sim_studies, "The
physics rate moves the RUL"). ``scripts/studies/sim/sim_rate_study.py`` prints the table.
"""

from typing import Dict, List, Sequence

from lifespan_bringup_py.strategies import face_offsets
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, push_at_offset, run_actions

RATES = (120.0, 240.0, 480.0, 960.0)
WINDOWS = (0.0, 1.0 / 60.0, 1.0 / 30.0, 1.0 / 10.0)
PUSHES = {'push at -0.7 half-width': -0.7, 'push at the centre': 0.0,
          'push at +0.7 half-width': 0.7}

#: {strategy: {physics_hz: [RUL per window]}}
Table = Dict[str, Dict[float, List[float]]]


def study(tool_id: str, model: ToolModel, rates: Sequence[float] = RATES,
          windows: Sequence[float] = WINDOWS, seed: int = 0) -> Table:
    """
    Run every strategy at every rate; the RUL under each window (0 = raw substeps).

    :param tool_id: the tool (built-in id: the door task needs its ready pose).
    :param model: that tool's prepared FEA model.
    """
    offsets = face_offsets(model.tool)
    rows: Table = {}

    def ruls(env):
        return [estimate_rul(model, env.load_history(window_s=w)).rul for w in windows]
    for hz in rates:
        env = ObjectMovingEnv(ObjectMovingConfig(tool=tool_id, physics_hz=hz))
        try:
            for name, fraction in PUSHES.items():
                push_at_offset(env, offsets[fraction], seed=seed)
                rows.setdefault('Object-Moving, ' + name, {})[hz] = ruls(env)
        finally:
            env.close()
        env = DoorOpeningEnv(DoorOpeningConfig(tool=tool_id, physics_hz=hz))
        try:
            for name, actions in DOOR_STRATEGIES.items():
                run_actions(env, actions, seed=seed)
                rows.setdefault('Door-Opening, ' + name, {})[hz] = ruls(env)
        finally:
            env.close()
    return rows


def print_table(rows: Table, windows: Sequence[float] = WINDOWS) -> None:
    """Print the RULs and, per strategy, the max/min over the rates of each column."""
    print('%-48s %7s %s' % ('strategy', 'Hz', ' '.join(
        '%10s' % ('raw' if w == 0 else '1/%g s' % round(1 / w)) for w in windows)))
    for name, by_rate in rows.items():
        for hz, values in by_rate.items():
            print('%-48s %7g %s' % (name, hz, ' '.join('%10.3g' % v for v in values)))
        spread = []
        for i in range(len(windows)):
            column = [v[i] for v in by_rate.values()]
            spread.append(max(column) / min(column) if min(column) > 0 else float('inf'))
        print('%-48s %7s %s' % ('', 'max/min', ' '.join('%10.3g' % s for s in spread)))
