"""
How the tool's RUL depends on the physics rate, raw and with window-averaged loads.

Runs Tool1's scripted strategies of both tasks at several physics rates (same control
period, seed 0) and prints the one-episode RUL from the raw substep loads and from loads
averaged over windows of 1/60, 1/30 and 1/10 s (``ToolTaskEnv.load_history(window_s)``).
A RUL that moves with the physics rate measures the contact solver, not the episode.
Run: env/run.sh python scripts/sim_rate_study.py  (about 2 min)
"""

from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, front_face, push_at_offset, run_actions

RATES = (120.0, 240.0, 480.0, 960.0)
WINDOWS = (0.0, 1.0 / 60.0, 1.0 / 30.0, 1.0 / 10.0)


def ruls(model, env):
    return [estimate_rul(model, env.load_history(window_s=w)).rul for w in WINDOWS]


def main() -> None:
    model = ToolModel.from_id('tool1')
    lo, hi = front_face(model.tool)
    pushes = {'push at -0.7 half-width': lo + 0.15 * (hi - lo), 'push at the centre':
              0.5 * (lo + hi), 'push at +0.7 half-width': hi - 0.15 * (hi - lo)}
    rows = {}
    for hz in RATES:
        env = ObjectMovingEnv(ObjectMovingConfig(physics_hz=hz))
        for name, u in pushes.items():
            push_at_offset(env, u, seed=0)
            rows.setdefault('Object-Moving, ' + name, {})[hz] = ruls(model, env)
        env.close()
        env = DoorOpeningEnv(DoorOpeningConfig(physics_hz=hz))
        for name, actions in DOOR_STRATEGIES.items():
            run_actions(env, actions, seed=0)
            rows.setdefault('Door-Opening, ' + name, {})[hz] = ruls(model, env)
        env.close()
    print('Tool1, one-episode RUL (executions), seed 0')
    print('%-48s %7s %10s %10s %10s %10s' % ('strategy', 'Hz', 'raw', '1/60 s', '1/30 s',
                                             '1/10 s'))
    for name, by_rate in rows.items():
        for hz, values in by_rate.items():
            print('%-48s %7g %s' % (name, hz, ' '.join('%10.3g' % v for v in values)))
        spread = [max(v[i] for v in by_rate.values()) / min(v[i] for v in by_rate.values())
                  if min(v[i] for v in by_rate.values()) > 0 else float('inf')
                  for i in range(len(WINDOWS))]
        print('%-48s %7s %s' % ('', 'max/min', ' '.join('%10.3g' % s for s in spread)))


if __name__ == '__main__':
    main()
