"""
Benchmark: the monitoring loop's wrench sample rate and CPU cost, on the model of ur_rtde.

Runs Object-Moving-sized moves (3 cm in 0.25 s) through :class:`UrArm` on the fake, with
its clock in real time (``real_time_factor=1``: each virtual second sleeps one real
second), and prints side by side:

- the monitored move (ours): asynchronous moveL, loop at 125 Hz: samples per move, the
  sample rate in real time, and the CPU time the process spent per second of motion;
- the blocking move (the naive way, what the arm did before): one wrench read after the
  move, so a force overrun during it goes unseen.

The fake's own controller model runs in the same process, so the CPU figure includes it:
it is an upper bound of the loop's cost against a real controller.

Usage: ``env/run.sh python scripts/bench/bench_monitor.py [--moves 40]``
"""

import argparse
import math
import time

from lifespan_sim.hardware.arm import UrArm
from lifespan_sim.hardware.envelope import SafetyEnvelope
from lifespan_sim.hardware.fake_rtde import FakeUr
import numpy as np

DOWN = (math.pi, 0.0, 0.0)


def monitored(moves: int):
    fake = FakeUr(pose=(0.30, 0.0, 0.20) + DOWN, real_time_factor=1.0)
    arm = UrArm(fake.control(), fake.receive(), SafetyEnvelope().around(DOWN),
                clock=fake.clock, keepalive=False)
    samples, wall0, cpu0, t0 = 0, time.perf_counter(), time.process_time(), fake.t
    for k in range(moves):
        x = 0.30 + 0.03 * ((k + 1) % 2)
        samples += len(arm.move_to((x, 0.0, 0.20) + DOWN, 0.25).times)
    wall, cpu, virtual = time.perf_counter() - wall0, time.process_time() - cpu0, fake.t - t0
    return samples / moves, samples / wall, cpu / wall, virtual / moves


def blocking(moves: int):
    fake = FakeUr(pose=(0.30, 0.0, 0.20) + DOWN, real_time_factor=1.0)
    control, receive = fake.control(), fake.receive()
    wall0, cpu0, t0 = time.perf_counter(), time.process_time(), fake.t
    for k in range(moves):
        x = 0.30 + 0.03 * ((k + 1) % 2)
        before = fake.t
        control.moveL([x, 0.0, 0.20, *DOWN], 0.25, 3.0)
        time.sleep(fake.t - before)             # the blocking call lasts the move
        np.asarray(receive.getActualTCPForce())
    wall, cpu, virtual = time.perf_counter() - wall0, time.process_time() - cpu0, fake.t - t0
    return 1.0, moves / wall, cpu / wall, virtual / moves


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--moves', type=int, default=40)
    args = parser.parse_args(argv)
    rows = [('monitored (ours, 125 Hz loop)', monitored(args.moves)),
            ('blocking moveL (naive)', blocking(args.moves))]
    print('%-32s %16s %18s %16s %14s' % ('', 'samples / move', 'samples / s (real)',
                                         'CPU s / wall s', 'move length s'))
    for name, (per_move, rate, cpu, length) in rows:
        print('%-32s %16.1f %18.1f %16.3f %14.3f' % (name, per_move, rate, cpu, length))
    print('(the blocking move takes one wrench reading after it: a force overrun during '
          'the move is not seen)')


if __name__ == '__main__':
    main()
