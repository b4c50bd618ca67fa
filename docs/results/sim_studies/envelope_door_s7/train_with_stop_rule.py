"""
Driver of the seed-7 door runs: lifespan-train with the door's stop rule patched in.

Made before the least stop penalty was committed (lifespan_sim.tasks.Task.stop_outcome);
``STOP=tight`` is that rule with the door's lower reward bound -0.02 (the committed one
takes -0.038). Usage, as run for envelope_door_s7/::

    STOP=tight env/run.sh python docs/results/sim_studies/envelope_door_s7/train_with_stop_rule.py \\
        --task door_opening --tool tool1 --method baseline --seed 7 --episodes 2500 \\
        --timesteps 100000 --checkpoint-every 250 --env success_extra=2 --out OUT
"""
import os
import sys

from lifespan_policy import runner
from lifespan_sim import tasks
from lifespan_sim.tasks import Outcome

if os.environ.get('STOP', '') == 'tight':
    def stop_outcome(self, steps):
        """Return the least stop penalty with the bounds (-0.02, 1)."""
        lo, hi = -0.02, 1.0
        T = self.config.max_episode_steps
        return Outcome(T * lo - (steps - 1) * hi - (hi - lo), False, False)
    tasks.DoorOpeningTask.stop_outcome = stop_outcome
sys.exit(runner.main(sys.argv[1:]))
