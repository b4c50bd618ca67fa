"""
A rendered frame of a trained policy's contact, beside where on the tool it pushed.

:func:`contact_frame` runs one deterministic execution of a run's checkpoint in-process
(the same task env as training, headless TinyRenderer), renders the scene after every
step, and keeps the step whose peak contact force on the tool is largest. The figure
has that frame on the left and, on the right, the tool's outline with every contact of
the execution (tool frame, coloured by force magnitude, the step's contacts ringed).
"""

import pathlib

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402, I100 - after selecting the backend
import numpy as np  # noqa: E402


def _peak(history) -> float:
    if not len(history.force):
        return 0.0
    return float(np.max(np.linalg.norm(history.force[:, :2], axis=1)))


def _draw_contacts(fig, ax, tool, history, step_loads) -> None:
    """Draw the tool's outline, every contact of the execution, and the frame's circled."""
    for region in tool.regions:
        poly = np.vstack([region.polygon, region.polygon[:1]]) * 1000.0
        ax.fill(poly[:, 0], poly[:, 1], color='0.88', ec='0.4', lw=0.8)
    for cut in tool.cutouts:
        poly = np.vstack([cut, cut[:1]]) * 1000.0
        ax.fill(poly[:, 0], poly[:, 1], color='white', ec='0.4', lw=0.8)
    if len(history.force):
        magnitude = np.linalg.norm(history.force[:, :2], axis=1)
        sc = ax.scatter(history.point[:, 0] * 1000.0, history.point[:, 1] * 1000.0,
                        c=magnitude, cmap='viridis', s=10, zorder=3)
        fig.colorbar(sc, ax=ax, label='contact force (N)')
    if step_loads is not None and len(step_loads.force):
        ax.scatter(step_loads.point[:, 0] * 1000.0, step_loads.point[:, 1] * 1000.0,
                   facecolors='none', edgecolors='red', s=60, lw=1.0, zorder=4,
                   label='contacts of the frame')
        ax.legend(fontsize=8, loc='lower left')
    ax.set_aspect('equal')
    ax.set_xlabel('tool x (mm)')
    ax.set_ylabel('tool y (mm)')
    ax.set_title('where it pushed: every contact of the execution', fontsize=9)


def contact_frame(run_dir, path, seed: int = 10_000, title: str = '') -> dict:
    """
    Draw the contact figure of ``run_dir``'s checkpoint to ``path``; return its figures.

    Returns ``{'step', 'peak_force_n', 'steps', 'success'}`` of the execution drawn.
    """
    from lifespan_policy import checkpoint
    from lifespan_policy.train import TrainConfig
    from lifespan_sim.tasks import make_task_env, task_entry
    from lifespan_tools.tool import load_tool
    run_dir = pathlib.Path(run_dir)
    sac, state = checkpoint.load_policy(run_dir / 'checkpoint.zip')
    config = TrainConfig(**state['config'])
    env = make_task_env(config.task, render_mode='rgb_array', tool=config.tool,
                        **config.env_overrides)
    env.camera = task_entry(config.task).camera or env.camera    # None: the env's own
    env.image_size = (480, 360)
    try:
        obs, _ = env.reset(seed=seed)
        best = (-1.0, 0, env.render())
        done, step, info = False, 0, {}
        while not done:
            obs, _, terminated, truncated, info = env.step(
                sac.predict(obs, deterministic=True)[0])
            step += 1
            peak = _peak(env.history[-1])
            if peak > best[0]:
                best = (peak, step, env.render())
            done = terminated or truncated
        history = env.load_history()
        step_loads = env.history[best[1] - 1] if best[1] else None
    finally:
        env.close()
    tool = load_tool(config.tool)
    fig, (ax_img, ax_tool) = plt.subplots(1, 2, figsize=(10, 4.2),
                                          gridspec_kw={'width_ratios': [1.35, 1]})
    ax_img.imshow(best[2])
    ax_img.set_axis_off()
    ax_img.set_title('step %d of %d, peak contact force %.1f N' % (best[1], step, best[0]),
                     fontsize=9)
    _draw_contacts(fig, ax_tool, tool, history, step_loads)
    fig.suptitle(title or '%s, %s, %s' % (config.task, config.tool, config.method))
    fig.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {'step': best[1], 'peak_force_n': best[0], 'steps': step,
            'success': bool(info.get('task_success', False))}
