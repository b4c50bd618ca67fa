"""
Memory over many resets of both task envs (reset = restoreState, not reloading).

Every 10th reset is followed by one step, so contacts and the history are exercised too.
Prints the process's resident memory every 1000 resets; run:
env/run.sh python scripts/studies/sim/sim_reset_memory.py [N]
"""

import resource
import sys
import time

from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv


def rss_mb() -> float:
    with open('/proc/self/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    for name, cls, action in (('Object-Moving', ObjectMovingEnv, [1.0, 0.0]),
                              ('Door-Opening', DoorOpeningEnv, [0.0, 0.0, -1.0])):
        env = cls()
        env.reset(seed=0)
        env.step(action)
        start = rss_mb()
        t0 = time.perf_counter()
        print('%s\n resets  rss_mb  growth_mb' % name)
        for i in range(1, n + 1):
            env.reset(seed=i)
            if i % 10 == 0:
                env.step(action)
            if i % 1000 == 0:
                print('%7d  %6.1f  %+8.2f' % (i, rss_mb(), rss_mb() - start))
        print(' %.2f ms per reset (with a step every 10th)'
              % (1e3 * (time.perf_counter() - t0) / n))
        env.close()


if __name__ == '__main__':
    main()
