"""
``lifespan-train``: a resumable in-process training run with checkpoints and a CSV log.

Every ``--checkpoint-every`` episodes (and at the end) the run is checkpointed to
``OUT/checkpoint.zip`` (:mod:`lifespan_policy.checkpoint`, atomic) and the episode log to
``OUT/episodes.csv`` (atomic too). ``--resume`` continues from the checkpoint: no episode
is lost or repeated, because the log is the one saved with the checkpoint and the
episode ids continue from it; the episodes after the last checkpoint of a killed run are
run again. Progress and an ETA go to standard error.
"""

import argparse
import csv
import io
import pathlib
import sys
import time
from typing import List

from lifespan_policy import checkpoint
from lifespan_policy.parameters import (DEFAULT_CHECKPOINT_EVERY, GRAPH_PARAMETERS,
                                        LEARNER_PARAMETERS)
from lifespan_policy.train import (EpisodeRecorder, make_run_env, make_sac, TIME_LIMITS,
                                   TrainConfig)
from lifespan_tools.atomic import atomic_write
from lifespan_tools.cli import command
from lifespan_tools.params import add_arguments, table

#: what the name of a run made without the safety envelope contains
NO_ENVELOPE = 'noenvelope'
FIELDS = ('episode', 'timesteps', 'success', 'rul', 'torque', 'task_measure', 'arn_lower',
          'arn_upper')


def write_csv(path: pathlib.Path, rows: List[dict]) -> None:
    """Write the episode log atomically."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write(path, out.getvalue())


#: The run's own defaults (the learner's are :class:`TrainConfig`'s): steps and the
#: episodes between checkpoints; lifespan-train and learner_node read them from here.


def _start(config: TrainConfig, env, ckpt, progress):
    """Return ``(sac, rows)``: resumed from ``ckpt``, or new (``ckpt`` None)."""
    if ckpt is None:
        return make_sac(config, env), []
    sac, rows = checkpoint.restore(ckpt, env)
    print('resumed at %d timesteps, episode %d' % (sac.num_timesteps, len(rows)),
          file=progress)
    return sac, rows


def run(config: TrainConfig, total_timesteps: int, out_dir,
        checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
        resume: bool = False, model=None, progress=sys.stderr, episodes: int = 0,
        tensorboard: bool = False, progress_bar: bool = False, env=None):
    """
    Train (or resume) to ``total_timesteps``; return ``(sac, rows)``.

    :param episodes: if > 0, also stop once this many episodes have ended (the paper's
        budget E). The run stops at the step after the last one, so that the terminal
        transition of episode E is stored.
    :param tensorboard: write SB3's scalars (``train/...``, ``rollout/...``) and the
        episode figures (``lifespan/...``, see :class:`EpisodeRecorder`) to ``OUT/tb``.
    :param progress_bar: SB3's progress bar (tqdm, with an ETA) on the terminal.
    :param env: the wrapped env to train on (the graph path's); None: the in-process env
        of ``config`` with the FEA of ``model``.
    """
    if checkpoint_every < 1:
        raise ValueError('checkpoint_every must be >= 1')
    if episodes < 0:
        raise ValueError('episodes must be >= 0')
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt, log_path = out / 'checkpoint.zip', out / 'episodes.csv'
    if env is None:
        env = make_run_env(config, model)
    sac, rows = _start(config, env, ckpt if resume and ckpt.exists() else None, progress)
    if tensorboard:
        sac.tensorboard_log = str(out / 'tb')
    start, t0 = sac.num_timesteps, time.time()

    class Checkpointing(EpisodeRecorder):
        saved = len(rows)

        def _on_step(self) -> bool:
            # SB3 stores a step's transition after this callback: stopping on the step
            # where episode E ends would lose its terminal transition.
            if episodes and len(self.rows) >= episodes:
                return False
            return super()._on_step()

        def _on_rollout_end(self) -> None:
            # Here the terminal transition is stored: an episode boundary.
            if len(self.rows) - self.saved < checkpoint_every:
                return
            checkpoint.save(ckpt, self.model, env, self.rows, config)
            write_csv(log_path, self.rows)
            self.saved = len(self.rows)
            rate = (self.num_timesteps - start) / max(time.time() - t0, 1e-9)
            print('episode %d, %d/%d timesteps, %.0f steps/s, ETA %.0f s' % (
                len(self.rows), self.num_timesteps, total_timesteps, rate,
                (total_timesteps - self.num_timesteps) / max(rate, 1e-9)), file=progress)

    recorder = Checkpointing(rows)
    remaining = total_timesteps - sac.num_timesteps
    if remaining > 0 and not (episodes and len(rows) >= episodes):
        sac.learn(total_timesteps=remaining, callback=recorder, reset_num_timesteps=False,
                  progress_bar=progress_bar, tb_log_name='sac')
    checkpoint.save(ckpt, sac, env, recorder.rows, config)
    write_csv(log_path, recorder.rows)
    return sac, recorder.rows


def env_overrides(items: List[str]) -> dict:
    """Return ``{field: value}`` of ``FIELD=VALUE`` items (numbers, true/false, else text)."""
    out = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or not name.strip():
            raise ValueError('--env takes FIELD=VALUE, got %r' % item)
        value = {'true': True, 'false': False}.get(text.strip().lower(), text.strip())
        if isinstance(value, str):
            for kind in (int, float):
                try:
                    value = kind(value)
                    break
                except ValueError:
                    pass
        out[name.strip()] = value
    return out


def build_parser() -> argparse.ArgumentParser:
    """Return ``lifespan-train``'s options (the learner's defaults: TrainConfig's)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    d = TrainConfig()
    graph, learner = table(GRAPH_PARAMETERS), table(LEARNER_PARAMETERS)
    # learner_node's parameters (lifespan_policy.parameters), but the run folder's three
    add_arguments(parser, [graph['task'], graph['tool']] + [
        p for p in LEARNER_PARAMETERS if p.name not in ('out_dir', 'resume', 'tensorboard')])
    parser.add_argument('--target-entropy', type=float, default=d.target_entropy,
                        help="the entropy SAC's automatic coefficient aims at (default: "
                             '-dim(action))')
    parser.add_argument('--observe-time', action='store_true',
                        help='append t / T to the observation (outside the paper; '
                             'in-process runs only)')
    parser.add_argument('--env', action='append', default=[], metavar='FIELD=VALUE',
                        help="a field of the task's config (TrainConfig.env_overrides), e.g. "
                             'success_extra=6; repeatable')
    parser.add_argument('--fea-model', choices=('plane_stress', 'plate'), default=d.fea_model,
                        help='the FEA model of the RUL (plate: with bending)')
    parser.add_argument('--out', required=True, help=learner['out_dir'].description)
    add_arguments(parser, [learner['resume'], learner['tensorboard']])
    parser.add_argument('--progress-bar', action='store_true',
                        help="SB3's progress bar with an ETA (a terminal, not a log file)")
    return parser


@command('lifespan-train')
def main(argv=None) -> int:
    """Command-line entry (``lifespan-train``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    try:
        overrides = env_overrides(args.env)
    except ValueError as exc:
        parser.error(str(exc))
    if overrides.get('envelope') is False and NO_ENVELOPE not in pathlib.Path(args.out).name:
        parser.error("a run without the robot's safety envelope (envelope=false) says so in "
                     'its name: put %r in the --out folder name' % NO_ENVELOPE)
    try:
        config = TrainConfig(method=args.method, task=args.task, tool=args.tool,
                             seed=args.seed, batch_size=args.batch_size,
                             learning_starts=args.learning_starts, arn_mode=args.arn_mode,
                             learning_rate=args.learning_rate, tau=args.tau,
                             target_entropy=args.target_entropy,
                             env_overrides=overrides, fea_model=args.fea_model,
                             bootstrap_time_limit=TIME_LIMITS[args.time_limit],
                             observe_time=args.observe_time)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        run(config, args.timesteps, args.out, args.checkpoint_every, args.resume,
            episodes=args.episodes, tensorboard=args.tensorboard,
            progress_bar=args.progress_bar)
    except checkpoint.CheckpointError as exc:
        print('lifespan-train: %s' % exc, file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
