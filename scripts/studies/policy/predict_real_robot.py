"""
The paper's real-robot table, predicted from our own policies on the notched tools.

For each entry (task, tool, method) a trained policy runs ``--episodes`` deterministic
executions in the sim on the *notched* tool (``tool1_notched``, ``tool2_notched``: the
printed tools' notches), and the FEA sums each element's damage over them, as a damage
ledger does. The S-N coefficient a is then calibrated on one entry, Object-Moving Tool1
Baseline, so that the paper's 844 executions sum to damage 1
(:mod:`lifespan_fea.calibrate`; b stays 8). Every other entry's executions to failure
follow from its damage per execution under that a, and are set beside the paper's.

Policies are trained on the plain tools (the paper notches the real ones only), e.g.::

    env/ros2-run lifespan_policy lifespan-train --method ours --task object_moving \
        --tool tool2 --seed 0 --timesteps 15000 --out out/real_table/object_moving_tool2_ours
    env/ros2-run lifespan_policy lifespan-train --method baseline --task door_opening \
        --tool tool1 --seed 0 --episodes 2500 --timesteps 20000 \
        --out out/real_table/door_opening_tool1_baseline

Usage::

    env/run.sh python scripts/studies/policy/predict_real_robot.py --episodes 10 \
        --entry object_moving/tool1/ours=out/demo_40k/runs/ours/checkpoint.zip \
        --entry object_moving/tool1/baseline=out/demo_40k/runs/baseline/checkpoint.zip \
        ... --out docs/fea/real_robot_predicted.md
"""

import argparse
import dataclasses
import json
import pathlib

from lifespan_fea.calibrate import calibrate, FailedTrial
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_policy.checkpoint import load_policy
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
import numpy as np

#: The paper's real-robot table: mean successful executions to failure (3 trials);
#: "over N": stopped at N without failure.
PAPER = {('object_moving', 'tool1', 'ours'): '1682 ± 88',
         ('object_moving', 'tool1', 'baseline'): '844 ± 46',
         ('object_moving', 'tool2', 'ours'): 'over 900',
         ('object_moving', 'tool2', 'baseline'): '281 ± 48',
         ('door_opening', 'tool1', 'ours'): 'over 1900',
         ('door_opening', 'tool1', 'baseline'): '611 ± 11',
         ('door_opening', 'tool2', 'ours'): '824 ± 86',
         ('door_opening', 'tool2', 'baseline'): '522 ± 18'}
#: The entry a is calibrated on, and its executions to failure in the paper.
ANCHOR, ANCHOR_EXECUTIONS = ('object_moving', 'tool1', 'baseline'), 844


def policy_damage_maps(env, sac, model, seeds):
    """
    Run ``sac`` deterministically on ``env`` once from each seed.

    Returns (each execution's element damage map, successes, envelope stops); the FEA is
    ``model``'s default pipeline (``estimate_rul``, full map).
    """
    maps, wins, stops = [], 0, 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        for _ in range(env.config.max_episode_steps):
            obs, _, terminated, truncated, info = env.step(
                sac.predict(obs, deterministic=True)[0])
            if terminated or truncated:
                break
        wins += bool(info['task_success'])
        stops += getattr(env, 'last_stop', None) is not None
        maps.append(estimate_rul(model, env.load_history(), full_map=True).element_damage)
    return maps, wins, stops


def damage_per_execution(task, tool, method, checkpoint, episodes, cache):
    """
    Run one entry's policy on the notched tool.

    Returns (each element's damage per execution, success share, material); ``method``
    names the entry only.
    """
    notched = tool + '_notched'
    cls, cfg = ((ObjectMovingEnv, ObjectMovingConfig) if task == 'object_moving'
                else (DoorOpeningEnv, DoorOpeningConfig))
    env = cls(dataclasses.replace(cfg(), tool=notched))
    model = ToolModel.from_id(notched, cache_dir=pathlib.Path(cache))
    sac, _ = load_policy(checkpoint)
    try:
        maps, wins, _ = policy_damage_maps(env, sac, model, range(50_000, 50_000 + episodes))
    finally:
        env.close()
    total = np.zeros(model.mesh.n_elements)
    for damage in maps:
        total += damage
    return total / episodes, wins / episodes, model.tool.material


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--entry', action='append', required=True,
                        help='TASK/TOOL/METHOD=CHECKPOINT')
    parser.add_argument('--episodes', type=int, default=10)
    parser.add_argument('--cache', default='out/fea_cache')
    parser.add_argument('--out', help='markdown file to write')
    args = parser.parse_args(argv)
    found = {}
    for spec in args.entry:
        key, path = spec.split('=', 1)
        key = tuple(key.split('/'))
        per, success, material = damage_per_execution(*key, path, args.episodes, args.cache)
        found[key] = {'damage_per_execution': float(per.max()), 'success': success,
                      'weakest_element': int(np.argmax(per)), 'material': material}
        print(json.dumps({'entry': '/'.join(key), 'success': success,
                          'damage_per_execution': float(per.max())}), flush=True)
    if ANCHOR not in found:
        parser.error('the anchor %s must be among the entries' % '/'.join(ANCHOR))
    anchor = found[ANCHOR]
    a0, b0 = anchor['material'].basquin_a, anchor['material'].basquin_b
    fit = calibrate([FailedTrial(ANCHOR_EXECUTIONS,
                                 ANCHOR_EXECUTIONS * anchor['damage_per_execution'], a0, b0,
                                 'anchor')])
    lines = [HEADER % (args.episodes, ANCHOR_EXECUTIONS, fit.basquin_a, a0, b0),
             '| task | tool | method | sim success (notched tool) | damage per execution '
             '(a = 1e62) | predicted executions to failure | paper |',
             '|---|---|---|---|---|---|---|']
    for key in sorted(found, key=lambda k: (k[0] != 'object_moving', k[1], k[2])):
        f = found[key]
        predicted = fit.basquin_a / (a0 * f['damage_per_execution'])
        shown = '%.0f' % predicted if predicted >= 1 else '%.2g (breaks in the first)' % predicted
        lines.append('| %s | %s | %s | %.0f%% | %.3g | %s%s | %s |' % (
            *key, 100 * f['success'], f['damage_per_execution'], shown,
            ' (anchor)' if key == ANCHOR else '', PAPER.get(key, '–')))
    text = '\n'.join(lines) + '\n'
    print(text)
    if args.out:
        pathlib.Path(args.out).write_text(text)
    return 0


HEADER = """# The paper's real-robot table, predicted

Generated by `scripts/studies/policy/predict_real_robot.py` (commands in its docstring).
Each policy ran %d deterministic executions in the sim on the notched tool; the FEA summed
each element's damage over them. a was calibrated so that Object-Moving Tool1 Baseline's
%d executions sum to damage 1: a = %.3g (the file's a = %.3g, b = %g kept). Every other
entry follows from its damage per execution under that a.
"""


if __name__ == '__main__':
    main()
