"""
Memory over many resets of the Object-Moving env (reset = restoreState, not reloading).

Prints the process's resident memory every 1000 resets; run:
env/run.sh python scripts/sim_reset_memory.py [N]
"""

import resource
import sys
import time

from lifespan_sim.object_moving import ObjectMovingEnv


def rss_mb() -> float:
    with open('/proc/self/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    env = ObjectMovingEnv()
    env.reset(seed=0)
    start = rss_mb()
    t0 = time.perf_counter()
    print('resets  rss_mb  growth_mb')
    for i in range(1, n + 1):
        env.reset(seed=i)
        if i % 1000 == 0:
            print('%6d  %6.1f  %+8.2f' % (i, rss_mb(), rss_mb() - start))
    print('%.2f ms per reset' % (1e3 * (time.perf_counter() - t0) / n))
    env.close()


if __name__ == '__main__':
    main()
