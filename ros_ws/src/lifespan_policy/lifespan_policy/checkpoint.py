"""
Training checkpoints: one file, written atomically, verified before anything is unpickled.

A checkpoint is a zip of members and a manifest:

- ``model.zip``: SB3's own save (policy, optimizers, ``log_ent_coef``, counters);
- ``replay_buffer.pkl``: the :class:`~lifespan_policy.buffer.LifespanReplayBuffer`, with
  its episode table and the ARN normaliser;
- ``rng.pkl``: the states of numpy's global generator (SB3 samples batches with it),
  torch's, Python's, the env's, its action space's and the wrapper's episode seeds;
- ``state.json``: the next episode id, the timesteps, the episode log;
- ``manifest.json``: format, and the SHA-256 of every member.

SB3's ``model.save`` writes straight to the target and loads ``data`` with cloudpickle, so
the whole file goes through :func:`lifespan_tools.atomic.atomic_write`, and loading
checks the manifest and every member's hash first: a file this module did not write, or
that was changed, is refused before any unpickling.
"""

import dataclasses
import hashlib
import io
import json
import os
import pathlib
import pickle
import random
import time
from typing import Dict
import zipfile

from lifespan_tools.atomic import atomic_write
import numpy as np
import torch

FORMAT = 'lifespan-checkpoint-1'
MEMBERS = ('model.zip', 'replay_buffer.pkl', 'rng.pkl', 'state.json')


class CheckpointError(ValueError):
    """A checkpoint that is not ours, is incomplete, or was changed."""


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def save(path, sac, wrapper, rows, config=None) -> None:
    """
    Write a checkpoint of a run at an episode boundary (see the module docstring).

    :param config: the run's :class:`~lifespan_policy.train.TrainConfig`, kept in
        ``state.json`` so that evaluation knows the task, tool and method.
    """
    model = io.BytesIO()
    sac.save(model)
    buffer = io.BytesIO()
    pickle.dump(sac.replay_buffer, buffer)
    env = wrapper.unwrapped
    rng = {'numpy': np.random.get_state(), 'torch': torch.get_rng_state(),
           'python': random.getstate(),
           'env': env.np_random.bit_generator.state if env._np_random is not None else None,
           'action_space': sac.action_space.np_random.bit_generator.state,
           'episode_seeds': wrapper.episode_seeds.bit_generator.state}
    # Saved mid-episode (the final save when learn() stops), the episode in progress will
    # not be continued: the resumed run's first episode needs an id of its own.
    running = bool(np.any(getattr(sac.replay_buffer, '_t', np.zeros(1)) > 0))
    state = {'next_episode': wrapper.episode + int(running),
             'num_timesteps': int(sac.num_timesteps),
             'rows': rows, 'wall_time': time.time(),
             'config': None if config is None else dataclasses.asdict(config)}
    members = {'model.zip': model.getvalue(), 'replay_buffer.pkl': buffer.getvalue(),
               'rng.pkl': pickle.dumps(rng), 'state.json': json.dumps(state).encode()}
    manifest = {'format': FORMAT, 'sha256': {k: _digest(v) for k, v in members.items()}}
    out = io.BytesIO()
    with zipfile.ZipFile(out, 'w', zipfile.ZIP_STORED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        zf.writestr('manifest.json', json.dumps(manifest))
    data = out.getvalue()
    pause = float(os.environ.get('LIFESPAN_TEST_SLOW_SAVE_S', '0') or 0)

    def write(fh):
        fh.write(data[:len(data) // 2])
        if pause > 0:                       # tests: a window to kill the writer mid-save
            fh.flush()
            time.sleep(pause)
        fh.write(data[len(data) // 2:])
    atomic_write(path, write)


def read(path) -> Dict[str, bytes]:
    """Return the verified members of a checkpoint; CheckpointError if it is not sound."""
    try:
        with zipfile.ZipFile(pathlib.Path(path)) as zf:
            manifest = json.loads(zf.read('manifest.json'))
            if not isinstance(manifest, dict) or manifest.get('format') != FORMAT:
                raise CheckpointError('%s: not a checkpoint of this project' % path)
            sha = manifest.get('sha256', {})
            members = {}
            for name in MEMBERS:
                data = zf.read(name)
                if sha.get(name) != _digest(data):
                    raise CheckpointError('%s: %s does not match its manifest hash'
                                          % (path, name))
                members[name] = data
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise CheckpointError('%s: cannot read the checkpoint: %s' % (path, exc)) from exc
    return members


def load_policy(path):
    """Return ``(sac, state)`` of a verified checkpoint, for acting only (no env, no buffer)."""
    from stable_baselines3 import SAC
    members = read(path)
    sac = SAC.load(io.BytesIO(members['model.zip']), env=None, device='cpu')
    return sac, json.loads(members['state.json'])


def restore(path, env_wrapper):
    """
    Load a verified checkpoint into a new SAC on ``env_wrapper``: ``(sac, rows)``.

    The run continues with the next episode id and the saved random streams; the env
    starts a new episode (checkpoints are taken at episode boundaries).
    """
    from stable_baselines3 import SAC
    members = read(path)
    sac = SAC.load(io.BytesIO(members['model.zip']), env=env_wrapper)
    sac.replay_buffer = pickle.loads(members['replay_buffer.pkl'])
    sac.replay_buffer.device = sac.device
    if hasattr(sac.replay_buffer, 'cut_running_episodes'):
        # The env starts a fresh episode: one cut mid-way at the save gets no R_life.
        sac.replay_buffer.cut_running_episodes()
    state = json.loads(members['state.json'])
    rng = pickle.loads(members['rng.pkl'])
    np.random.set_state(rng['numpy'])
    torch.set_rng_state(rng['torch'])
    random.setstate(rng['python'])
    sac.action_space.np_random.bit_generator.state = rng['action_space']
    if rng['env'] is not None and hasattr(env_wrapper.unwrapped, 'np_random'):
        env_wrapper.unwrapped.np_random.bit_generator.state = rng['env']
    if rng.get('episode_seeds') is not None:
        env_wrapper.episode_seeds.bit_generator.state = rng['episode_seeds']
    # SB3 re-seeded the env on load: its next reset would replay the first episode's draws.
    sac.env._reset_seeds()
    sac._last_obs = None                    # a fresh episode at the next learn()
    env_wrapper.episode = int(state['next_episode']) - 1
    return sac, list(state['rows'])
