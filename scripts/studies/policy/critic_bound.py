r"""
The critic's overestimation on Object-Moving: look at a run's critic, or train with a bound.

Every Object-Moving task reward is -(d_x + d_y + alpha_dis d_ee) <= 0, so for the baseline
(task reward only) every true value is below 0; a critic above 0 overestimates.

- ``inspect RUN [RUN ...]``: from each run's ``checkpoint.zip``: the entropy coefficient,
  the critic's mean Q over the last 3,000 stored transitions against its Bellman target
  (r + gamma (min Q'(s', a') - alpha log pi(a'|s')), a' from the policy), the rewards the
  critic trains on, Q by the step within an episode (episodes that succeeded apart from
  those that failed), and Q at three start states of the task.
- ``train OUT --tool T --method M --seed S --bound B``: a run of ``lifespan-train``
  (Object-Moving, E = 2,500 episodes, the grid's settings) whose target critic is clamped
  at B (0 for the baseline: the bound of its true values); it prints how many bootstrap
  values the bound clamped. Until the critic goes above B the clamp changes nothing.

Run (the figures in docs/results/policy_sessions, 2026-12-20)::

    env/run.sh python scripts/studies/policy/critic_bound.py inspect \
        out/grid_e2500/object_moving_tool3_baseline_s2
    env/run.sh python scripts/studies/policy/critic_bound.py train \
        out/critic_bound/tool3_baseline_s2 \
        --tool tool3 --method baseline --seed 2 --bound 0
"""

import argparse
import io
import pathlib
import pickle
import sys
import zipfile

import numpy as np
import torch


def inspect(run: pathlib.Path, tool: str = 'tool1') -> None:
    """Print the critic's figures of one run (see the module docstring)."""
    import gymnasium as gym
    import lifespan_sim  # noqa: F401 - registers the tasks
    from stable_baselines3 import SAC
    with zipfile.ZipFile(run / 'checkpoint.zip') as zf:
        sac = SAC.load(io.BytesIO(zf.read('model.zip')), device='cpu')
        buf = pickle.loads(zf.read('replay_buffer.pkl'))
    n = buf.buffer_size if buf.full else buf.pos
    batch = buf._get_samples(np.arange(max(n - 3000, 0), n))
    alpha = float(torch.exp(sac.log_ent_coef.detach())) if sac.log_ent_coef is not None else float(
        sac.ent_coef_tensor)
    with torch.no_grad():
        a2, logp2 = sac.actor.action_log_prob(batch.next_observations)
        q2 = torch.min(torch.cat(sac.critic_target(batch.next_observations, a2), 1), 1,
                       keepdim=True)[0]
        target = batch.rewards + (1 - batch.dones) * sac.gamma * (
            q2 - alpha * logp2.reshape(-1, 1))
        q = torch.cat(sac.critic(batch.observations, batch.actions), 1)
    print('%s: alpha %.3g; last %d transitions: Q %.2f, its Bellman target %.2f, '
          'reward %.3f (min %.3f, max %.3f), -alpha log pi(next) %.3f' % (
              run, alpha, len(batch.rewards), float(q.mean()), float(target.mean()),
              float(batch.rewards.mean()), float(batch.rewards.min()),
              float(batch.rewards.max()), float((-alpha * logp2).mean())))
    by_step(buf, sac, np.arange(max(n - 6000, 0), n))
    env = gym.make('lifespan/ObjectMoving-v0', tool=tool)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        o = torch.as_tensor(obs[None], dtype=torch.float32)
        with torch.no_grad():
            mean, log_std, _ = sac.actor.get_action_dist_params(o)
            qs = [float(x) for x in sac.critic(o, torch.tanh(mean))]
        print('  start state %d: Q %s at the mean action %s' % (
            seed, np.round(qs, 2), np.round(torch.tanh(mean).numpy()[0], 2)))
    env.close()


def by_step(buf, sac, rows: np.ndarray) -> None:
    """
    Print Q by the step t within an episode, successful and failed episodes apart.

    Per step: Q at the stored action, the reward, |ee - object| and |object - goal|; an
    episode's success is the buffer's episode table's.
    """
    obs, act = buf.observations[rows, 0], buf.actions[rows, 0]
    with torch.no_grad():
        q = torch.min(torch.cat(sac.critic(torch.as_tensor(obs, dtype=torch.float32),
                                           torch.as_tensor(act, dtype=torch.float32)), 1),
                      1)[0].numpy()
    step = buf.steps[rows, 0]
    closed, success, _, _ = buf.episode_outcome(rows, np.zeros(len(rows), dtype=np.int64))
    kinds = (('success', success), ('failed', closed & ~success))
    for name, mask in kinds:
        for t in (0, 5, 10, 15, 19):
            m = mask & (step == t)
            if m.any():
                print('  %s episodes, t = %2d (%4d transitions): Q %6.2f, reward %.3f, '
                      '|ee - object| %.3f m, |object - goal| %.3f m' % (
                          name, t, m.sum(), q[m].mean(), buf.rewards[rows, 0][m].mean(),
                          np.linalg.norm(obs[m][:, :2], axis=1).mean(),
                          np.linalg.norm(obs[m][:, 2:4], axis=1).mean()))


def train(args) -> int:
    """Train one run with the target critic clamped at ``args.bound``."""
    import lifespan_policy.runner as runner
    from lifespan_policy.train import make_sac
    clamped = {'values': 0, 'batches': 0}

    def bounded_sac(config, env):
        sac = make_sac(config, env)
        forward = sac.critic_target.forward

        def clamped_forward(obs, actions):
            qs = forward(obs, actions)
            clamped['batches'] += 1
            clamped['values'] += int(sum(int((q > args.bound).sum()) for q in qs))
            return tuple(q.clamp(max=args.bound) for q in qs)
        sac.critic_target.forward = clamped_forward
        return sac

    runner.make_sac = bounded_sac       # a fresh run only: a resumed one loads plain SAC
    try:
        return runner.main(['--out', args.out, '--task', 'object_moving', '--tool', args.tool,
                            '--method', args.method, '--seed', str(args.seed),
                            '--timesteps', '60000', '--episodes', '2500'])
    finally:
        print('bootstrap values clamped at %g: %d in %d batches (two critics each)' % (
            args.bound, clamped['values'], clamped['batches']))


def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    look = sub.add_parser('inspect')
    look.add_argument('runs', nargs='+', type=pathlib.Path)
    look.add_argument('--tool', default='tool1', help='the task tool of the start states')
    run = sub.add_parser('train')
    run.add_argument('out')
    run.add_argument('--tool', default='tool3')
    run.add_argument('--method', default='baseline')
    run.add_argument('--seed', type=int, default=2)
    run.add_argument('--bound', type=float, default=0.0)
    args = parser.parse_args(argv)
    if args.command == 'inspect':
        for path in args.runs:
            inspect(path, args.tool)
        return 0
    if (pathlib.Path(args.out) / 'checkpoint.zip').exists():
        parser.error('%s has a checkpoint: the bound applies to fresh runs only' % args.out)
    return train(args)


if __name__ == '__main__':
    sys.exit(main())
