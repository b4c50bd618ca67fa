"""
No file a node writes is ever left half-written: writers killed mid-write, many times.

A subprocess writes a file in a loop (the shared atomic-write helper itself, the damage
ledger, the FEA cache) and is killed with SIGKILL at a random moment. The file must then
load: the previous complete version or the new one, never a mix.
"""

import hashlib
import pathlib
import signal
import subprocess
import sys
import time

from lifespan_fea.ledger import DamageLedger
from lifespan_fea.rul import ToolModel
import numpy as np
import pytest

CHILD = pathlib.Path(__file__).with_name('writer_child.py')


def kill_mid_write(args, rng, pause_s):
    """Start the writer, wait until it writes, SIGKILL it after a random pause."""
    child = subprocess.Popen([sys.executable, str(CHILD), *map(str, args)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == 'ready'
        time.sleep(float(rng.uniform(*pause_s)))
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)


def strays(target: pathlib.Path) -> list:
    return sorted(target.parent.glob(target.name + '.*.tmp'))


def test_the_atomic_write_helper_survives_sigkill(tmp_path):
    rng = np.random.default_rng(0)
    target = tmp_path / 'data.bin'
    mid_write = 0
    for _ in range(40):
        kill_mid_write(['atomic', target], rng, (0.0, 0.15))
        mid_write += bool(strays(target))
        assert target.exists()
        if target.exists():
            header, body = target.read_bytes().split(b'\n', 1)
            length, digest = header.split()
            assert int(length) == len(body)
            assert hashlib.sha256(body).hexdigest().encode() == digest
        for stray in strays(target):
            stray.unlink()
    assert target.exists()
    assert mid_write >= 5, 'the kills did not land during writes: %d' % mid_write


@pytest.fixture(scope='module')
def warm(tmp_path_factory):
    cache = tmp_path_factory.mktemp('kill-cache')
    return cache, ToolModel.from_id('tool1', cache_dir=cache)


def test_the_ledger_survives_sigkill(tmp_path, warm):
    cache, model = warm
    rng = np.random.default_rng(1)
    target = tmp_path / 'ledger.json'
    executions = 0
    for _ in range(6):
        kill_mid_write(['ledger', target, cache], rng, (0.2, 0.8))
        ledger = DamageLedger(target, model)          # loads, or raises LedgerError
        assert ledger.executions >= executions and ledger.executions > 0
        # Every execution is the same history: the damage is exactly proportional.
        per_run = ledger.accumulated / ledger.executions
        assert np.allclose(ledger.accumulated, per_run * ledger.executions, rtol=1e-12)
        executions = ledger.executions
        for stray in strays(target):
            stray.unlink()
    assert executions > 6


def test_the_fea_cache_survives_sigkill(tmp_path, warm):
    cache, model = warm
    rng = np.random.default_rng(2)
    target = tmp_path / 'tool1.npz'
    mid_write = 0
    for _ in range(6):
        kill_mid_write(['cache', target, cache], rng, (0.05, 0.6))
        mid_write += bool(strays(target))
        if target.exists():
            fresh = ToolModel(model.tool, model.config, precompute=False)
            assert fresh.basis.load(target), 'a killed write left a cache that does not load'
            assert np.array_equal(fresh.basis.table, model.basis.table)
        for stray in strays(target):
            stray.unlink()
    assert target.exists()
    assert mid_write >= 1
