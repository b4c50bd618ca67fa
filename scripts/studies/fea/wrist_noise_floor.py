"""
Where the wrist's RUL error with sensor noise comes from: the force, the point, or both.

``scripts/studies/fea/wrist_validation.py`` runs each episode once per noise setting, so its noisy
column rests on one draw of the sensor's noise per episode. Here each episode runs once,
its flange readings are kept, and the sensor is replayed over them with ``--draws``
independent draws of the datasheet noise (:class:`~lifespan_sim.wrist_sensor.SensorNoise`).
Each draw is rebuilt as the simulator rebuilds it, and also as four hybrids, on the
samples that both the noise-free and the noisy rebuild place:

- ``point exact``: the noisy rebuild's force at the noise-free rebuild's point (within
  0.1-0.3 mm of the simulator's contacts): what any better placing of the point could
  reach at best;
- ``force exact``: the noise-free force at the noisy point;
- ``white only`` and ``offset only``: the sensor with one of its two errors (its
  thresholds follow that part's noise, as ``WristConfig.for_noise`` sets them).

Every row: the share of episodes within 0.5 dex of RUL(contacts) over all draws, the
median signed error (log10 RUL(wrench) - log10 RUL(contacts): negative is a life too
short), and the same share by the band of RUL(contacts) the episode lies in.

Usage (Object-Moving front-face pushes on Tools 1-4, and optionally trained policies)::

    env/run.sh python scripts/studies/fea/wrist_noise_floor.py --seeds 3 --draws 5 \
        --policy ours=out/grid_e2500/object_moving_tool1_ours_s0/checkpoint.zip \
        --out docs/fea/wrist_noise_floor.md
"""

import argparse
import dataclasses
import math
import pathlib
import time

from lifespan_fea.rul import ToolModel
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.wrist_sensor import SensorNoise, WristSensor
from lifespan_tools.history import LoadHistory
from lifespan_tools.wrist import reconstruct
import numpy as np
from wrist_validation import cases, episode, rul_of

#: Bands of RUL(contacts), executions.
BANDS = ((0.0, 1e8), (1e8, 1e10), (1e10, math.inf))
VARIANTS = ('as rebuilt', 'point exact', 'force exact', 'white only', 'offset only')


def record(env, act, seed):
    """Run one episode; return (contact loads, per-step sensor inputs)."""
    sensor = env.wrist()
    steps, plain = [], sensor.loads

    def loads(start, times, readings, rotations):
        steps.append((start, np.array(times), np.array(readings), np.array(rotations)))
        return plain(start, times, readings, rotations)

    sensor.loads = loads
    try:
        contacts, _, _, _ = episode(env, act, seed)
    finally:
        del sensor.loads
    return contacts, steps


def rebuild(env, steps, noise, rng):
    """Replay the recorded steps through a sensor with ``noise``; return per-step loads."""
    ideal, config = env.wrist(), env.wrist_config(noise)
    sensor = WristSensor(ideal.outline, ideal.carried, (ideal.rotation, ideal.offset), config,
                         noise, ideal.rate_hz)
    sensor.begin_episode(rng)
    out = []
    for step in steps:
        clock, wrench = sensor.sample(*step)
        out.append(reconstruct(clock, wrench, sensor.outline, config).history)
    return out


def hybrid(clean, noisy, point_from_clean):
    """One history: the samples both place, the point of one and the force of the other."""
    parts = []
    for a, b in zip(clean, noisy):
        common = np.intersect1d(a.sample, b.sample)
        ia, ib = np.searchsorted(a.sample, common), np.searchsorted(b.sample, common)
        point, force = ((a.point[ia], b.force[ib]) if point_from_clean
                        else (b.point[ib], a.force[ia]))
        parts.append(LoadHistory.from_arrays(a.time, common, point, force, min_samples=0))
    return LoadHistory.concat(parts)


def signed_dex(rul, reference):
    """Return log10 rul - log10 reference (NaN unless both are finite and positive)."""
    if not (0.0 < rul < math.inf and 0.0 < reference < math.inf):
        return math.nan
    return math.log10(rul) - math.log10(reference)


def study(args):
    """Yield one row per (case, seed, draw, variant)."""
    noise = SensorNoise()
    parts = {'white only': dataclasses.replace(noise, force_bias_n=0.0, torque_bias_nm=0.0),
             'offset only': dataclasses.replace(noise, force_sigma_n=0.0, torque_sigma_nm=0.0)}
    envs, models = {}, {}
    for task, tool, strategy, factory in cases(args):
        if task != 'object_moving':
            continue
        if tool not in envs:
            envs[tool] = ObjectMovingEnv(dataclasses.replace(
                ObjectMovingConfig(tool=tool), loads_from='wrench',
                wrench_line_hz=args.line_hz))
            models[tool] = ToolModel.from_id(tool, cache_dir=pathlib.Path(args.cache))
        env, model = envs[tool], models[tool]
        for seed in range(args.seeds):
            contacts, steps = record(env, factory(env), seed)
            reference, _ = rul_of(model, contacts)
            clean = rebuild(env, steps, None, None)
            for draw in range(args.draws):
                rng = [seed, draw, 0x5E50]
                noisy = rebuild(env, steps, noise, np.random.default_rng(rng))
                histories = {'as rebuilt': LoadHistory.concat(noisy),
                             'point exact': hybrid(clean, noisy, True),
                             'force exact': hybrid(clean, noisy, False)}
                for name, part in parts.items():
                    histories[name] = LoadHistory.concat(
                        rebuild(env, steps, part, np.random.default_rng(rng)))
                for name, history in histories.items():
                    yield {'tool': tool, 'strategy': strategy, 'seed': seed, 'draw': draw,
                           'variant': name, 'rul_contacts': reference,
                           'signed_dex': signed_dex(rul_of(model, history)[0], reference)}
    for env in envs.values():
        env.close()


def summarise(rows):
    """Return the markdown table of the study."""
    head = ['| variant | episodes x draws | within 0.5 dex | median signed dex | '
            + ' | '.join('RUL %s' % _band(lo, hi) for lo, hi in BANDS) + ' |',
            '|---' * (4 + len(BANDS)) + '|']
    for name in VARIANTS:
        rs = [r for r in rows if r['variant'] == name and math.isfinite(r['rul_contacts'])]
        if not rs:
            continue
        d = np.array([r['signed_dex'] for r in rs])
        within = np.abs(np.nan_to_num(d, nan=math.inf)) <= 0.5
        bands = []
        for lo, hi in BANDS:
            k = np.array([lo <= r['rul_contacts'] < hi for r in rs])
            bands.append('%.0f%% of %d' % (100 * within[k].mean(), k.sum()) if k.any() else '-')
        head.append('| %s | %d | **%.0f%%** | %+.2f | %s |' % (
            name, len(rs), 100 * within.mean(), float(np.nanmedian(d)), ' | '.join(bands)))
    return '\n'.join(head)


def _band(lo, hi):
    return ('< %.0e' % hi if lo == 0 else '>= %.0e' % lo if math.isinf(hi)
            else '%.0e-%.0e' % (lo, hi)).replace('e+', 'e')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--draws', type=int, default=5, help='noise draws per episode')
    parser.add_argument('--tools', nargs='*', default=['tool1', 'tool2', 'tool3', 'tool4'])
    parser.add_argument('--policy', action='append', default=[],
                        help='NAME=CHECKPOINT of a trained Object-Moving policy')
    parser.add_argument('--line-hz', type=float, default=0.0,
                        help='wrench_line_hz of the noisy rebuild (0: none, the default)')
    parser.add_argument('--cache', default='out/fea_cache')
    parser.add_argument('--out', help='markdown file to write')
    args = parser.parse_args(argv)
    args.door_tools = []
    t0 = time.perf_counter()
    rows = list(study(args))
    table = summarise(rows)
    print(table)
    print('%d rows, %.0f s' % (len(rows), time.perf_counter() - t0))
    if args.out:
        pathlib.Path(args.out).write_text(HEADER + table + '\n')
    return 0


HEADER = """# The wrist's RUL with sensor noise: what limits it

Generated by `scripts/studies/fea/wrist_noise_floor.py` (the command is in its docstring). Each
Object-Moving episode ran once; its flange readings were replayed through the sensor
with several independent draws of the datasheet noise. "point exact" and "force exact"
mix the noisy rebuild with the noise-free one (whose points lie within 0.1-0.3 mm of the
simulator's contacts) on the samples both place. The RUL columns split the episodes by
RUL(contacts), executions.

"""


if __name__ == '__main__':
    main()
