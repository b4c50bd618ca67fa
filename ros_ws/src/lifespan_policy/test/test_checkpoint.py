"""Checkpoints: killed mid-run and mid-save, resumed with no lost or repeated episode."""

import csv
import os
import pathlib
import signal
import subprocess
import sys
import time
import zipfile

from lifespan_policy import checkpoint
import numpy as np
import pytest

ARGS = ['--timesteps', '160', '--learning-starts', '30', '--checkpoint-every', '2']


def _run(out, env, extra=()):
    return subprocess.Popen([sys.executable, '-m', 'lifespan_policy.runner', '--out',
                             str(out), *ARGS, *extra], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _episodes(out):
    with open(out / 'episodes.csv') as fh:
        return [int(r['episode']) for r in csv.DictReader(fh)]


@pytest.fixture
def env(tmp_path_factory):
    e = dict(os.environ, LIFESPAN_CACHE_DIR=str(tmp_path_factory.mktemp('fea')))
    return e


def test_killed_during_a_save_then_resumed(tmp_path, env):
    out = tmp_path / 'run'
    slow = dict(env, LIFESPAN_TEST_SLOW_SAVE_S='8')
    child = _run(out, slow)
    ckpt = out / 'checkpoint.zip'
    # Wait for the first checkpoint, then for the second save's temporary file: kill
    # the writer in the middle of that save.
    deadline = time.time() + 240
    while time.time() < deadline and not ckpt.exists():
        time.sleep(0.2)
    assert ckpt.exists(), child.stderr.read() if child.poll() is not None else 'no save'
    first = checkpoint.read(ckpt)
    while time.time() < deadline and not list(out.glob('checkpoint.zip.*.tmp')):
        time.sleep(0.1)
    assert list(out.glob('checkpoint.zip.*.tmp')), 'no second save seen'
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    # The interrupted save left the first checkpoint intact.
    assert checkpoint.read(ckpt) == first
    done = _run(out, env, ['--resume'])
    _, err = done.communicate(timeout=300)
    assert done.returncode == 0, err
    assert 'resumed at' in err
    ids = _episodes(out)
    assert ids == list(range(len(ids))) and len(ids) >= 4       # none lost, none repeated
    members = checkpoint.read(ckpt)
    import pickle
    buf = pickle.loads(members['replay_buffer.pkl'])
    assert buf.size() == 160 and buf.episodes_ended == len(ids)


def test_a_changed_or_foreign_file_is_refused_before_unpickling(tmp_path):
    bad = tmp_path / 'checkpoint.zip'
    with zipfile.ZipFile(bad, 'w') as zf:
        zf.writestr('manifest.json', '{"format": "lifespan-checkpoint-1", "sha256": {}}')
        for name in checkpoint.MEMBERS:
            zf.writestr(name, b'cos\nsystem\n(S"echo pwned"\ntR.')
    with pytest.raises(checkpoint.CheckpointError, match='manifest hash'):
        checkpoint.read(bad)
    bad.write_bytes(b'not a zip at all')
    with pytest.raises(checkpoint.CheckpointError, match='cannot read'):
        checkpoint.read(bad)
    with zipfile.ZipFile(bad, 'w') as zf:
        zf.writestr('manifest.json', '{"format": "someone-else"}')
    with pytest.raises(checkpoint.CheckpointError, match='not a checkpoint'):
        checkpoint.read(bad)
    assert pathlib.Path(bad).exists()


def test_resuming_from_a_mid_episode_checkpoint_starts_a_new_episode(tmp_path):
    """The final checkpoint of a run stopped mid-episode: the cut episode is not merged."""
    from lifespan_policy.runner import run
    from lifespan_policy.train import TrainConfig
    config = TrainConfig(method='ours', tool='tool1', seed=4, learning_starts=30)
    sac, _ = run(config, 47, tmp_path / 'run', checkpoint_every=1000)
    assert sac.replay_buffer._t[0] > 0                         # stopped mid-episode
    sac, _ = run(config, 80, tmp_path / 'run', checkpoint_every=1000, resume=True)
    buf = sac.replay_buffer
    assert buf.steps[47, 0] == 0                               # a new episode at t = 0
    assert buf.episodes[47, 0] != buf.episodes[46, 0]
    assert buf.cut_episodes == 1
    cut = buf.episodes[46, 0]
    assert buf.life_rewards(np.nonzero(buf.episodes[:80, 0] == cut)[0],
                            np.zeros(int(np.sum(buf.episodes[:80, 0] == cut)), int)).sum() == 0
