"""
A first in-process training run of one method, then a deterministic evaluation.

Trains SAC (the lifespan replay buffer of ``--method``) on Object-Moving with ``--tool``
for ``--timesteps`` environment steps, writes the per-episode CSV, then runs ``--trials``
evaluation episodes (randomized starts and parameters, deterministic policy) and prints
the RUL (mean, median, geometric mean), the success rate and the final object-goal
distance as JSON. One torch thread: run one per core.

Run: env/run.sh python scripts/train_first_results.py --method ours --seed 0 \
        --timesteps 15000 --out out/first/ours_s0
"""

import argparse
import json
import pathlib

from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_policy.runner import write_csv
from lifespan_policy.train import make_env, METHODS, train, TrainConfig
import numpy as np
import torch


def evaluate(sac, config, model, trials, seed0=10_000):
    env = make_env(config)
    ruls, success, dist = [], [], []
    for i in range(trials):
        obs, _ = env.reset(seed=seed0 + i)
        done = False
        while not done:
            action, _ = sac.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        try:
            ruls.append(min(estimate_rul(model, env.unwrapped.load_history()).rul, 1e12))
        except ValueError:
            ruls.append(float('nan'))
        success.append(bool(info.get('task_success', False)))
        dist.append(float(np.linalg.norm(obs[2:4])))
    env.close()
    r = np.array(ruls)
    ok = np.isfinite(r) & (r > 0)
    return {'trials': trials, 'success_rate': float(np.mean(success)),
            'rul_mean': float(np.nanmean(r)), 'rul_std': float(np.nanstd(r)),
            'rul_median': float(np.nanmedian(r)),
            'rul_geomean': float(np.exp(np.mean(np.log(r[ok])))) if ok.any() else None,
            'final_distance_m_mean': float(np.mean(dist)), 'refused': int(np.sum(~ok))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--method', choices=METHODS, default='ours')
    parser.add_argument('--tool', default='tool1')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--timesteps', type=int, default=15_000)
    parser.add_argument('--trials', type=int, default=20)
    parser.add_argument('--arn-mode', choices=('linear', 'log'), default='linear')
    parser.add_argument('--out', required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model = ToolModel.from_id(args.tool, cache_dir=default_cache_dir())
    config = TrainConfig(method=args.method, tool=args.tool, seed=args.seed,
                         arn_mode=args.arn_mode)
    sac, rows = train(config, args.timesteps, model=model)
    write_csv(pathlib.Path(str(out) + '_episodes.csv'), rows)
    result = evaluate(sac, config, model, args.trials)
    result.update(method=args.method, tool=args.tool, seed=args.seed,
                  timesteps=args.timesteps, episodes=len(rows),
                  train_success_last100=float(np.mean([r['success'] for r in rows[-100:]])),
                  rul_failures=sac.replay_buffer.failed_values)
    pathlib.Path(str(out) + '_eval.json').write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == '__main__':
    main()
