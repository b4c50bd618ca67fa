"""
The long studies behind the docs' claims (``make test-slow``; kept out of ``make test``).

- The physics-rate study (docs/results/sim_studies, "The physics rate moves the
  RUL"): the ranking of Tool1's strategies holds at every rate and window, while the raw
  RUL falls by orders of magnitude from 240 to 960 Hz.
- Memory over many resets stays flat (docs/results/sim_studies: +0.1-0.2 MB over 10,000
  resets).
"""

from lifespan_bringup_py.rate_study import study, WINDOWS
from lifespan_fea.conditioning import ConditioningConfig
from lifespan_fea.rul import FeaConfig, ToolModel
from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv
from lifespan_tools.tool import load_tool
import pytest

pytestmark = pytest.mark.slow


def test_the_physics_rate_moves_the_raw_rul_but_not_the_ranking(tmp_path):
    """The pipeline before conditioning (raw samples, von Mises), as the README's table."""
    config = FeaConfig(conditioning=ConditioningConfig(mode='raw'), measure='von_mises')
    rows = study('tool1', ToolModel(load_tool('tool1'), config, cache_dir=tmp_path))
    pushes = {k: v for k, v in rows.items() if k.startswith('Object-Moving')}
    doors = {k: v for k, v in rows.items() if k.startswith('Door-Opening')}
    for hz in rows['Object-Moving, push at the centre']:
        for i, window in enumerate(WINDOWS):
            push = {k: v[hz][i] for k, v in pushes.items()}
            door = {k: v[hz][i] for k, v in doors.items()}
            where = (hz, window, push, door)
            assert max(push, key=push.get) == 'Object-Moving, push at the centre', where
            assert min(push, key=push.get) == 'Object-Moving, push at +0.7 half-width', where
            assert min(door, key=door.get) == 'Door-Opening, turn to press (hook)', where
    # Raw substeps: every strategy's life falls at least 2x from 240 to 960 Hz.
    for name, by_rate in rows.items():
        assert by_rate[960.0][0] < by_rate[240.0][0] / 2.0, (name, by_rate)


def _rss_mb() -> float:
    with open('/proc/self/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError('no VmRSS')


@pytest.mark.parametrize('cls,action', [(ObjectMovingEnv, [1.0, 0.0]),
                                        (DoorOpeningEnv, [0.0, 0.0, -1.0])])
def test_memory_stays_flat_over_many_resets(cls, action):
    env = cls()
    try:
        for i in range(1000):                   # warm up: allocator pools, caches
            env.reset(seed=i)
            if i % 10 == 0:
                env.step(action)
        start = _rss_mb()
        for i in range(1000, 6000):
            env.reset(seed=i)
            if i % 10 == 0:
                env.step(action)
        assert _rss_mb() - start < 2.0
    finally:
        env.close()
