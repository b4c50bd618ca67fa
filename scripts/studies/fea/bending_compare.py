"""
RUL with and without plate bending, side by side (docs/fea/bending.md).

Each episode's loads are evaluated twice by the exact reference paths: plane stress alone
(the normal loads dropped, as the pipeline does today) and membrane plus bending on the
worse face (:mod:`lifespan_fea.bending`). Cases: the Door-Opening strategies (Tools 1-2),
Object-Moving front-face pushes (Tools 1-4), and trained policies
(``--policy TASK/TOOL/NAME=CHECKPOINT``, ``--policy-seeds`` episodes each). For the
policies a second table gives each one's mean RUL under both models and, where a tool
has an ``ours`` and a ``baseline`` policy, their factor under each; ``--heatmaps DIR``
draws the element RUL of each policy's first episode under both models.

Names ``ours...`` and ``baseline...`` with the same suffix (``ours_s1``, ``baseline_s1``)
are paired. Object-Moving's contacts are recorded without the solver's friction along the
plate normal and on the mid-plane (``ObjectMovingConfig.out_of_plane_as_solved``);
``--om-as-solved`` keeps both, for the upper bound of the earlier table.

Usage (the policies of ``lifespan-reproduce --door-env success_extra=6``)::

    G=out/grid_door_extra6; S=success_extra6_s0
    env/run.sh python scripts/studies/fea/bending_compare.py --seeds 2 --policy-seeds 10 \
        --policy door_opening/tool1/ours=$G/door_opening_tool1_ours_$S/checkpoint.zip \
        --policy door_opening/tool1/baseline=$G/door_opening_tool1_baseline_$S/checkpoint.zip \
        --policy door_opening/tool2/ours=$G/door_opening_tool2_ours_$S/checkpoint.zip \
        --policy door_opening/tool2/baseline=$G/door_opening_tool2_baseline_$S/checkpoint.zip \
        --heatmaps docs/fea/bending --out docs/fea/bending.md
"""

import argparse
import json
import math
import pathlib

from lifespan_bringup_py.strategies import face_offsets
from lifespan_fea.bending import damage_with_bending
from lifespan_fea.plots import plot_rul
from lifespan_fea.rul import ToolModel
from lifespan_policy.checkpoint import load_policy
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, offset_policy
from lifespan_tools.tool import load_tool
import numpy as np


def run(env, act, seed):
    """Run one episode with ``act(obs, step)``; return its load history and success."""
    obs, _ = env.reset(seed=seed)
    success = False
    for k in range(env.config.max_episode_steps):
        obs, _, terminated, truncated, info = env.step(act(obs, k))
        success = bool(info['task_success'])
        if terminated or truncated:
            break
    return env.load_history(), success


def cases(args):
    """Yield (task, tool, name, act(env) -> act(obs, step))."""
    for tool in args.door_tools:
        for name, actions in DOOR_STRATEGIES.items():
            yield ('door_opening', tool, name, lambda env, a=actions: (
                lambda obs, k: np.asarray(a[min(k, len(a) - 1)], dtype=float)))
    for tool in args.tools:
        for fraction, u in face_offsets(load_tool(tool)).items():
            yield ('object_moving', tool, 'front face %+.1f' % fraction, lambda env, u=u: (
                lambda obs, k: offset_policy(obs, u, env.config.max_step_m)))
    for spec in args.policy:
        key, path = spec.split('=', 1)
        task, tool, name = key.split('/')
        sac, _ = load_policy(path)
        yield (task, tool, 'policy ' + name, lambda env, sac=sac: (
            lambda obs, k: sac.predict(obs, deterministic=True)[0]))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=2)
    parser.add_argument('--tools', nargs='*', default=['tool1', 'tool2', 'tool3', 'tool4'])
    parser.add_argument('--door-tools', nargs='*', default=['tool1', 'tool2'])
    parser.add_argument('--policy', action='append', default=[])
    parser.add_argument('--policy-seeds', type=int, default=None,
                        help='episodes per policy (default: --seeds)')
    parser.add_argument('--om-as-solved', action='store_true',
                        help="keep Object-Moving's friction along the plate normal and its "
                             "contacts' height as the solver gives them")
    parser.add_argument('--heatmaps', default=None, help="folder for the policies' RUL maps")
    parser.add_argument('--cache', default='out/fea_cache')
    parser.add_argument('--out')
    parser.add_argument('--summarise', metavar='JSONL',
                        help='only write the tables of the rows of an earlier run')
    args = parser.parse_args(argv)
    if args.summarise:
        rows = [json.loads(line) for line in pathlib.Path(args.summarise).read_text().split(
            '\n') if line.strip()]
        write(rows, [], args.out)
        return 0
    envs, models, rows, skipped = {}, {}, [], []
    for task, tool, name, factory in cases(args):
        if (task, tool) not in envs:
            envs[task, tool] = (ObjectMovingEnv(ObjectMovingConfig(
                tool=tool, out_of_plane_as_solved=args.om_as_solved))
                if task == 'object_moving' else DoorOpeningEnv(DoorOpeningConfig(tool=tool)))
        if tool not in models:
            models[tool] = ToolModel.from_id(tool, cache_dir=pathlib.Path(args.cache))
        env, model = envs[task, tool], models[tool]
        policy = name.startswith('policy ')
        n_seeds = args.policy_seeds if policy and args.policy_seeds else args.seeds
        for seed in range(n_seeds):
            history, success = run(env, factory(env), seed)
            try:
                result = damage_with_bending(model, history)
            except ValueError as exc:        # e.g. a simulator contact off the outline
                print('skipped %s %s %s seed %d: %s' % (task, tool, name, seed, exc),
                      flush=True)
                skipped.append('%s %s %s seed %d: %s' % (task, tool, name, seed, exc))
                continue
            em, ec = int(np.argmax(result.membrane)), int(np.argmax(result.combined))
            pm, pc = np.array(model.stress_points[em]), np.array(model.stress_points[ec])
            total = float(np.linalg.norm(history.force, axis=1).sum())
            rows.append({
                'task': task, 'tool': tool, 'case': name, 'seed': seed, 'success': success,
                'z_share': float(np.abs(history.force[:, 2]).sum() / total) if total else 0.0,
                'rul_plane': result.rul_membrane, 'rul_bending': result.rul_combined,
                'weakest_plane_mm': (pm * 1e3).round(1).tolist(),
                'weakest_bending_mm': (pc * 1e3).round(1).tolist(),
                'moved_mm': float(np.linalg.norm(pc - pm) * 1e3)})
            print(json.dumps(rows[-1]), flush=True)
            if policy and seed == 0 and args.heatmaps:
                heatmaps(model, history, result, pathlib.Path(args.heatmaps),
                         '%s_%s_%s' % (task, tool, name.split()[-1]))
    for env in envs.values():
        env.close()
    if args.out:
        pathlib.Path(args.out).with_suffix('.jsonl').write_text(
            ''.join(json.dumps(r) + '\n' for r in rows))
    write(rows, skipped, args.out)
    return 0


def write(rows, skipped, out) -> None:
    """Print the tables and write them to ``out`` (if given)."""
    table = (summarise(rows) + policy_table(rows)
             + ''.join('\n\nNot in the table: ' + s for s in skipped))
    print(table)
    if out:
        pathlib.Path(out).write_text(HEADER + table + '\n')


HEADER = """# RUL with and without plate bending

Generated by `scripts/studies/fea/bending_compare.py` (the command is in its docstring);
per-episode rows in `bending.jsonl` beside this file, RUL maps of the policies' first episodes in
`bending/`. Both columns are exact reference paths on the same episode: plane stress
with the normal loads dropped (`model: plane_stress`, the default), and membrane plus
Kirchhoff bending (Morley plate) on the worse face (`model: plate`; the estimate's fast
path gives the same to 1e-9). "z share": the share of the force magnitude normal to the
plate. "moved": how far the weakest element's stress point moves when bending is added.
Names ``ours...`` and ``baseline...`` with the same suffix (``ours_s1``, ``baseline_s1``)
are paired. Object-Moving's contacts are recorded without the solver's friction along the plate
normal and on the mid-plane (`ObjectMovingConfig.out_of_plane_as_solved`, see the FEA
README); as the solver gives them, its z share was 0.26-0.30 and bending cost 0.4-4.0
decades (an upper bound).

"""


def heatmaps(model, history, result, folder: pathlib.Path, stem: str) -> None:
    """Draw the element RUL of one episode under both models."""
    folder.mkdir(parents=True, exist_ok=True)
    step = max(len(history.point) // 40, 1)         # about 40 arrows of the in-plane load
    loads = (history.point[::step, :2], history.force[::step, :2])
    for label, damage in (('plane', result.membrane), ('plate', result.combined)):
        plot_rul(model.tool, model.mesh, damage, folder / ('%s_%s_rul.png' % (stem, label)),
                 loads, title='%s, %s: element RUL (%s)' % (
                     stem.replace('_', ' '), label,
                     'plane stress' if label == 'plane' else 'with bending'))


def policy_table(rows):
    """Return the policies' mean RULs under both models and ours / baseline under each."""
    policies = {}
    for r in rows:
        if r['case'].startswith('policy '):
            policies.setdefault((r['task'], r['tool']), {}).setdefault(
                r['case'].split()[-1], []).append(r)
    if not policies:
        return ''
    out = ['', '', '## Trained policies', '',
           'Mean RUL (executions) over the episodes; a mean <= 0 means the tool breaks in '
           'its first execution on average. Factors: ours / baseline of the mean RULs, and '
           'of the mean lives 1/D = RUL + 1 (executions a new tool lasts, defined where a '
           'tool breaks at once).', '',
           '| task | tool | policy | episodes | success | z share | mean RUL plane stress | '
           'mean RUL with bending | weakest point moved (median mm) |',
           '|---|---|---|---|---|---|---|---|---|']
    factors = []
    for (task, tool), by_name in policies.items():
        means = {}
        for name, rs in by_name.items():
            plane = float(np.mean([r['rul_plane'] for r in rs]))
            plate = float(np.mean([r['rul_bending'] for r in rs]))
            means[name] = (plane, plate)
            out.append('| %s | %s | %s | %d | %.2f | %.2f | %.3g | %.3g | %.1f |' % (
                task, tool, name, len(rs), np.mean([r['success'] for r in rs]),
                np.median([r['z_share'] for r in rs]), plane, plate,
                np.median([r['moved_mm'] for r in rs])))
        for name in means:
            other = name.replace('ours', 'baseline', 1)
            if name.startswith('ours') and other in means:
                (op, ob), (bp, bb) = means[name], means[other]
                factors.append('| %s | %s | %s | %s | %s | %s | %s |' % (
                    task, tool, name[len('ours'):].strip('_') or '–', _factor(op, bp),
                    _factor(ob, bb), _factor(op + 1, bp + 1), _factor(ob + 1, bb + 1)))
    if factors:
        out += ['', "Ours / baseline (policies paired by their name's suffix, e.g. the seed):",
                '',
                '| task | tool | pair | RUL, plane stress | RUL, with bending | life, plane '
                'stress | life, with bending |', '|---|---|---|---|---|---|---|'] + factors
    return '\n'.join(out)


def _factor(a, b):
    if not (math.isfinite(a) and math.isfinite(b)) or a <= 0 or b <= 0:
        return 'undefined (a mean RUL <= 0)'
    return '%.3g×' % (a / b)


def summarise(rows):
    """Return the markdown table, one row per case (medians over seeds)."""
    out = ['| task | tool | case | episodes | z share | RUL plane stress | RUL with bending | '
           'log10 ratio | weakest point moved (mm) |', '|---|---|---|---|---|---|---|---|---|']
    groups = {}
    for r in rows:
        if r['case'].startswith('policy '):
            continue
        groups.setdefault((r['task'], r['tool'], r['case']), []).append(r)
    for (task, tool, case), rs in groups.items():
        ratio = [math.log10(r['rul_bending'] / r['rul_plane']) for r in rs
                 if math.isfinite(r['rul_bending']) and math.isfinite(r['rul_plane'])]
        out.append('| %s | %s | %s | %d | %.2f | %.3g | %.3g | %s | %.1f |' % (
            task, tool, case, len(rs), np.median([r['z_share'] for r in rs]),
            np.median([r['rul_plane'] for r in rs]), np.median([r['rul_bending'] for r in rs]),
            '%+.2f' % np.median(ratio) if ratio else '–',
            np.median([r['moved_mm'] for r in rs])))
    return '\n'.join(out)


if __name__ == '__main__':
    main()
