"""
Per-call cost of a service call over a run: flat, not growing (ros2/rclpy#1374).

``fea_node`` and a client node on one executor thread (as the learner runs them); the
client calls ``estimate_rul`` with an empty history (refused at once, so the call is the
round trip alone) ``--calls`` times through :func:`lifespan_tools.guard.call`, then the
same through a nested ``LoadSample[]`` history and a flat one of a 60-sample step. Prints
the median cost of the first and last 200 calls side by side; growth is their ratio.
(This was a test; as a timing figure it belongs here: a busy 2-core machine made it fail.)

Run: env/run.sh python scripts/bench/bench_service_calls.py [--calls 1500]
"""

import argparse
import platform
import sys
import tempfile
import time

from lifespan_fea.bench import sliding_history
from lifespan_fea.fea_node import FeaNode
from lifespan_interfaces.srv import EstimateRul
from lifespan_tools.base_node import ThreadedSpin
from lifespan_tools.guard import call
from lifespan_tools.messages import history_to_msgs, set_history
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter


def costs(client, make_request, n):
    out = []
    for _ in range(n):
        request = make_request()
        t0 = time.perf_counter()
        call(client, request, 30.0)
        out.append(time.perf_counter() - t0)
    return np.array(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--calls', type=int, default=1500)
    args = parser.parse_args()
    context = Context()
    rclpy.init(context=context)
    cache = tempfile.mkdtemp(prefix='bench_calls_')
    fea = FeaNode(context=context, parameter_overrides=[
        Parameter('cache_dir', value=cache), Parameter('precompute_builtin', value=False)])
    node = rclpy.create_node('bench_calls', context=context)
    spinner = ThreadedSpin(fea, node)
    try:
        client = node.create_client(EstimateRul, 'estimate_rul')
        assert client.wait_for_service(timeout_sec=30.0)
        step = sliding_history(60, 0.25)
        nested = history_to_msgs(step)

        def flat():
            request = EstimateRul.Request(tool='nonexistent_tool')
            set_history(request, 'history', step, nested=False)
            return request
        rows = [
            ('empty history (refused)', lambda: EstimateRul.Request(tool='tool1')),
            ('60 samples, LoadSample[]', lambda: EstimateRul.Request(tool='nonexistent_tool',
                                                                     history=nested)),
            ('60 samples, flat', flat),
        ]
        print('machine: %s, Python %s; %d calls each; median ms of the first / last 200'
              % (platform.machine(), platform.python_version(), args.calls))
        for name, make in rows:
            c = costs(client, make, args.calls)
            first, last = np.median(c[:200]) * 1e3, np.median(c[-200:]) * 1e3
            print('%-28s first %6.3f ms  last %6.3f ms  growth %.2fx'
                  % (name, first, last, last / first))
    finally:
        spinner.close()
        fea.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    sys.exit(main())
