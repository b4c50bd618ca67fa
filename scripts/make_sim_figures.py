"""
Pictures of Object-Moving with each tool, mid-push with the front face (docs/sim/).

Run: env/run.sh python scripts/make_sim_figures.py
"""

import pathlib

from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'sim'


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    for ax, tool_id in zip(axes, ('tool1', 'tool2', 'tool3', 'tool4')):
        env = ObjectMovingEnv(ObjectMovingConfig(tool=tool_id), render_mode='rgb_array')
        env.reset(seed=0)
        for _ in range(4):
            env.step([1.0, 0.0])
        img = env.render()
        env.close()
        ax.imshow(img)
        ax.set_title('%s, front push (step 4)' % tool_id)
        ax.axis('off')
    path = OUT / 'object_moving_tools.png'
    fig.savefig(path, dpi=110, bbox_inches='tight')
    print(path)


if __name__ == '__main__':
    main()
