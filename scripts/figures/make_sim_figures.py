"""
Pictures, short videos and strategy tables of both tasks with each tool (docs/sim/).

- object_moving_tools.png: Object-Moving with Tool1-4, mid-push with the front face;
- door_opening_tools.png: Door-Opening with Tool1-3 (ready, handle pressed, door pulled);
- door_tool1_<strategy>_rul.png: Tool1's RUL heat-map after each scripted door strategy;
- object_moving_tool1.gif, door_opening_tool1.gif: one scripted episode each;
- strategies.md: the RUL of every scripted strategy, both tasks, each tool (seed 0).

Run: env/run.sh python scripts/figures/make_sim_figures.py  (about 2 min; FEA cache reused)
"""

import pathlib

from lifespan_bringup_py.strategies import compare_door_strategies, compare_offsets
from lifespan_fea.plots import plot_rul
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, offset_policy, run_actions
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parents[2] / 'docs' / 'sim'
OM_TOOLS = ('tool1', 'tool2', 'tool3', 'tool4')
DOOR_TOOLS = ('tool1', 'tool2', 'tool3')


def object_moving_pictures() -> None:
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    for ax, tool_id in zip(axes, OM_TOOLS):
        env = ObjectMovingEnv(ObjectMovingConfig(tool=tool_id), render_mode='rgb_array')
        env.reset(seed=0)
        for _ in range(4):
            env.step([1.0, 0.0])
        ax.imshow(env.render())
        env.close()
        ax.set_title('%s, front push (step 4)' % tool_id)
        ax.axis('off')
    fig.savefig(OUT / 'object_moving_tools.png', dpi=110, bbox_inches='tight')
    plt.close(fig)


def door_pictures() -> None:
    plan = DOOR_STRATEGIES['press, pull and lift']
    fig, axes = plt.subplots(len(DOOR_TOOLS), 3, figsize=(12, 3.3 * len(DOOR_TOOLS)))
    for row, tool_id in zip(axes, DOOR_TOOLS):
        env = DoorOpeningEnv(DoorOpeningConfig(tool=tool_id), render_mode='rgb_array')
        obs, _ = env.reset(seed=0)
        frames = [(env.render(), 'ready')]
        for k, action in enumerate(plan):
            obs, _, term, trunc, _ = env.step(action)
            if k == 0:
                frames.append((env.render(), 'handle pressed (%.0f deg)' % np.degrees(obs[3])))
            if term or trunc:
                break
        frames.append((env.render(), 'door at %.0f deg' % np.degrees(obs[4])))
        env.close()
        for ax, (img, what) in zip(row, frames):
            ax.imshow(img)
            ax.set_title('%s: %s' % (tool_id, what))
            ax.axis('off')
    fig.savefig(OUT / 'door_opening_tools.png', dpi=100, bbox_inches='tight')
    plt.close(fig)


def door_heat_maps() -> None:
    model = ToolModel.from_id('tool1')
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'))
    for name, actions in DOOR_STRATEGIES.items():
        run = run_actions(env, actions, seed=0)
        h = run['history']
        result = estimate_rul(model, h, full_map=True)
        slug = name.split(' (')[0].replace(',', '').replace(' ', '_')
        plot_rul(model.tool, model.mesh, result.element_damage,
                 OUT / ('door_tool1_%s_rul.png' % slug), loads=(h.point[:, :2], h.force[:, :2]),
                 title='tool1, door: %s\nRUL %.3g executions' % (name, result.rul))
    env.close()


def film(env, run_episode, path: pathlib.Path, every: int) -> None:
    """Write a GIF of one episode, a frame every ``every`` substeps."""
    frames = []

    def hook(k):
        if k % every == 0:
            frames.append(Image.fromarray(env.render()))
    env.substep_hook = hook
    run_episode()
    env.substep_hook = None
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)


def videos() -> None:
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'), render_mode='rgb_array')

    def push():
        obs, _ = env.reset(seed=0)
        for _ in range(env.config.max_episode_steps):
            obs, _, term, trunc, _ = env.step(offset_policy(obs, 0.0))
            if term or trunc:
                break
    film(env, push, OUT / 'object_moving_tool1.gif', every=15)
    env.close()
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'), render_mode='rgb_array')
    film(env, lambda: run_actions(env, DOOR_STRATEGIES['press, pull and lift'], seed=0),
         OUT / 'door_opening_tool1.gif', every=20)
    env.close()


def table_row(tool_id: str, result: dict) -> str:
    """Markdown row: each strategy's RUL, then best / worst of those that succeeded."""
    cells = ['%.3g%s' % (rul, '' if ok else ' (failed)') for ok, _, rul in result.values()]
    ruls = [rul for ok, _, rul in result.values() if ok]
    return '| %s | %s | %.3g× |' % (tool_id, ' | '.join(cells), max(ruls) / min(ruls))


def strategy_tables() -> str:
    lines = ['# Scripted strategies: one-episode RUL (executions), seed 0', '',
             'Generated by scripts/figures/make_sim_figures.py. "max/min" is the ratio of '
             'the best',
             'to the worst strategy that reached the goal. Without the robot safety '
             'envelope (envelope=False): what each strategy does to the tool, whatever force '
             'it takes.', '',
             '## Object-Moving (front-face pushes at offsets along the face)', '',
             '| tool | -0.7 half-width | centre | +0.7 half-width | max/min |',
             '|---|---|---|---|---|']
    for tool_id in OM_TOOLS:
        env = ObjectMovingEnv(ObjectMovingConfig(tool=tool_id, envelope=False))
        lines.append(table_row(tool_id, compare_offsets(env, ToolModel.from_id(tool_id))))
        env.close()
    lines += ['', '## Door-Opening', '', '| tool | %s | max/min |' % ' | '.join(DOOR_STRATEGIES),
              '|---|%s---|' % ('---|' * len(DOOR_STRATEGIES))]
    for tool_id in DOOR_TOOLS:
        env = DoorOpeningEnv(DoorOpeningConfig(tool=tool_id, envelope=False))
        lines.append(table_row(tool_id, compare_door_strategies(env,
                                                                ToolModel.from_id(tool_id))))
        env.close()
    return '\n'.join(lines) + '\n'


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    object_moving_pictures()
    door_pictures()
    door_heat_maps()
    videos()
    table = strategy_tables()
    (OUT / 'strategies.md').write_text(table)
    print(table)


if __name__ == '__main__':
    main()
