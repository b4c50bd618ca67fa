"""
PNG heat-maps over the tool outline, like the paper's figures.

The mesh and thickness, von Mises stress for one load sample, per-element damage, and RUL
on a log colour scale, each with a colour bar, the weakest point marked and the loads drawn
as arrows.
"""

import pathlib
from typing import Optional, Sequence

import matplotlib

matplotlib.use('Agg')

from lifespan_fea.damage import RUL_CAP  # noqa: E402, I100 - after selecting the backend
from lifespan_fea.mesh import Mesh  # noqa: E402
from lifespan_tools.tool import Tool  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
import matplotlib.colors as mcolors  # noqa: E402, I100
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _outline(ax, tool: Tool) -> None:
    geoms = [tool.solid.exterior] + list(tool.solid.interiors)
    for ring in geoms:
        x, y = ring.xy
        ax.plot(np.asarray(x) * 1e3, np.asarray(y) * 1e3, color='black', lw=0.8)
    mx, my = zip(*(tuple(tool.mount) + (tool.mount[0],)))
    ax.plot(np.asarray(mx) * 1e3, np.asarray(my) * 1e3, color='tab:blue', lw=1.0, ls='--',
            label='mount (clamped)')


def _field(ax, mesh: Mesh, values: np.ndarray, norm, cmap: str, label: str, fig) -> None:
    polys = mesh.nodes[mesh.elements[:, :3]] * 1e3
    coll = PolyCollection(polys, array=values, cmap=cmap, norm=norm, edgecolors='face',
                          linewidths=0.2)
    ax.add_collection(coll)
    fig.colorbar(coll, ax=ax, label=label, shrink=0.85)


def _finish(ax, fig, tool: Tool, title: str, path: pathlib.Path,
            weakest: Optional[Sequence[float]] = None, loads=None) -> pathlib.Path:
    _outline(ax, tool)
    if loads is not None:
        pts, forces = loads
        if len(pts):
            scale = 20.0 / max(float(np.linalg.norm(forces, axis=1).max()), 1e-12)
            ax.quiver(pts[:, 0] * 1e3 - forces[:, 0] * scale,
                      pts[:, 1] * 1e3 - forces[:, 1] * scale,
                      forces[:, 0] * scale, forces[:, 1] * scale, angles='xy',
                      scale_units='xy', scale=1, color='tab:green', width=0.004,
                      label='load (N, to scale)')
    if weakest is not None:
        ax.plot(weakest[0] * 1e3, weakest[1] * 1e3, marker='x', color='magenta', ms=10,
                mew=2.5, label='weakest element')
    ax.set_aspect('equal')
    ax.autoscale_view()
    ax.set_xlabel('x (mm, tool frame)')
    ax.set_ylabel('y (mm)')
    ax.set_title(title)
    ax.legend(loc='lower right', fontsize=7)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches='tight')
    plt.close(fig)
    return path


def plot_mesh(tool: Tool, mesh: Mesh, path: pathlib.Path) -> pathlib.Path:
    """Draw the mesh coloured by thickness, clamped nodes marked."""
    fig, ax = plt.subplots(figsize=(6, 6))
    polys = mesh.nodes[mesh.elements[:, :3]] * 1e3
    coll = PolyCollection(polys, array=mesh.thickness * 1e3, cmap='Greys', edgecolors='0.4',
                          linewidths=0.2, norm=mcolors.Normalize(0, mesh.thickness.max() * 1e3))
    ax.add_collection(coll)
    fig.colorbar(coll, ax=ax, label='thickness (mm)', shrink=0.85)
    c = mesh.nodes[mesh.clamped] * 1e3
    ax.plot(c[:, 0], c[:, 1], '.', ms=1.5, color='tab:blue', label='clamped nodes')
    return _finish(ax, fig, tool, '%s: %d T6 elements, %d nodes'
                   % (tool.name, mesh.n_elements, len(mesh.nodes)), path)


def plot_stress(tool: Tool, mesh: Mesh, vm: np.ndarray, path: pathlib.Path,
                loads=None, title: str = '') -> pathlib.Path:
    """Draw the von Mises stress (E,) of one load sample, MPa."""
    fig, ax = plt.subplots(figsize=(6, 6))
    _field(ax, mesh, vm / 1e6, mcolors.Normalize(0, max(float(vm.max()) / 1e6, 1e-9)), 'jet',
           'von Mises stress (MPa)', fig)
    weakest = mesh.stress_points[int(np.argmax(vm))]
    return _finish(ax, fig, tool, title or '%s: von Mises stress' % tool.name, path,
                   weakest, loads)


def plot_damage(tool: Tool, mesh: Mesh, damage: np.ndarray, path: pathlib.Path,
                loads=None, title: str = '') -> pathlib.Path:
    """Draw the per-element Miner damage of a history (linear colour scale)."""
    fig, ax = plt.subplots(figsize=(6, 6))
    top = max(float(damage.max()), 1e-300)
    _field(ax, mesh, damage, mcolors.Normalize(0, top), 'inferno_r', 'Miner damage D', fig)
    weakest = mesh.stress_points[int(np.argmax(damage))] if damage.max() > 0 else None
    return _finish(ax, fig, tool, title or '%s: damage per execution' % tool.name, path,
                   weakest, loads)


def plot_rul(tool: Tool, mesh: Mesh, damage: np.ndarray, path: pathlib.Path,
             loads=None, title: str = '', cap: float = RUL_CAP) -> pathlib.Path:
    """Draw the element RUL 1/D - 1 on a log colour scale (capped where D is tiny or 0)."""
    with np.errstate(divide='ignore'):
        rul = np.where(damage > 0, 1.0 / np.where(damage > 0, damage, 1.0) - 1.0, cap)
    rul = np.clip(rul, 1.0, cap)
    fig, ax = plt.subplots(figsize=(6, 6))
    lo = float(rul.min())
    _field(ax, mesh, rul, mcolors.LogNorm(lo, max(min(cap, lo * 1e6), lo * 10)), 'RdYlGn',
           'element RUL (executions, log scale)', fig)
    weakest = mesh.stress_points[int(np.argmin(rul))] if damage.max() > 0 else None
    return _finish(ax, fig, tool, title or '%s: RUL %.3g executions' % (tool.name, lo), path,
                   weakest, loads)


def _suffixed(prefix: pathlib.Path, what: str) -> pathlib.Path:
    return prefix.with_name('%s_%s.png' % (prefix.name, what))


def episode_figures(model, history, damage: np.ndarray, prefix: pathlib.Path,
                    label: str) -> list:
    """
    Write the stress (at the sample with the highest stress), damage and RUL heat-maps.

    :param model: the :class:`~lifespan_fea.rul.ToolModel` the history was evaluated on.
    :param damage: per-element damage of the history (E,).
    :param prefix: path prefix; ``_stress.png``, ``_damage.png``, ``_rul.png`` are added.
    :param label: words for the titles, e.g. ``'tool1, front push'``.
    """
    s = model.stress_history(history, conditioned=False)        # one row per raw sample
    vm = np.sqrt(np.maximum(s[0] ** 2 - s[0] * s[1] + s[1] ** 2 + 3.0 * s[2] ** 2, 0.0))
    peak = int(np.argmax(vm.max(axis=1)))
    sel = history.sample == peak
    at_peak = (history.point[sel, :2], history.force[sel, :2])
    everything = (history.point[:, :2], history.force[:, :2])
    rul = 1.0 / damage.max() - 1.0 if damage.max() > 0 else float('inf')
    prefix = pathlib.Path(prefix)
    return [
        plot_stress(model.tool, model.mesh, vm[peak], _suffixed(prefix, 'stress'), at_peak,
                    '%s: von Mises at t = %.2f s' % (label, history.time[peak])),
        plot_damage(model.tool, model.mesh, damage, _suffixed(prefix, 'damage'), everything,
                    '%s: damage per execution' % label),
        plot_rul(model.tool, model.mesh, damage, _suffixed(prefix, 'rul'), everything,
                 '%s: RUL %.3g executions' % (label, rul)),
    ]
