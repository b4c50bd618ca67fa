"""Experiment driver: lifespan-train with the door's stop rule patched (STOP env var)."""
import os, sys
from lifespan_sim import tasks
from lifespan_sim.tasks import Outcome
mode = os.environ.get('STOP', 'current')
if mode == 'tight':
    def stop_outcome(self, steps):
        lo, hi = -0.02, 1.0
        T = self.config.max_episode_steps
        return Outcome(T * lo - (steps - 1) * hi - (hi - lo), False, False)
    tasks.DoorOpeningTask.stop_outcome = stop_outcome
elif mode == 'const':
    def stop_outcome(self, steps):
        return Outcome(float(os.environ.get('STOP_R', '-1')), False, False)
    tasks.DoorOpeningTask.stop_outcome = stop_outcome
from lifespan_policy import runner
sys.exit(runner.main(sys.argv[1:]))
