"""
Benchmark of the per-episode RUL cost, three ways, printed side by side in one run.

(a) naive: a new sparse solve per load sample, then the ``rainflow`` package per element;
(b) library-only best: one factorisation and a batched solve, then ``rainflow`` per element;
(c) ours: precomputed unit-load responses, bounds, rainflow on few elements. Its
    conditioning matrix depends on the sample times only and is kept per tool model (an
    episode's times repeat from one episode to the next); "(c) new" is the cost when the
    times are new and the matrix is built.

The episode is Tool1 with 480 load samples, one contact sliding along the top edge with a
pulsating push. Every way must give the same RUL (relative 1e-9). Scaling runs the same
at finer meshes; there (a) solves a subset of samples and is scaled to 480, as printed.

``--bending``: the same episode with a normal share (a fifth of the force, as on the door)
and the contact off the mid-plane, in the ``plate`` model: ours (the pruned search over
both faces) against the exact unpruned reference of :mod:`lifespan_fea.bending` (a plate
solve per conditioned sample, rainflow on every element), and ours in plane stress.
"""

import argparse
import math
import os
import time
from typing import Callable, List

from lifespan_fea.conditioning import apply_conditioning
from lifespan_fea.damage import cycle_damage
from lifespan_fea.mesh import MeshConfig
from lifespan_fea.rul import estimate_rul, FeaConfig, ToolModel
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import load_tool
import numpy as np
import rainflow
import scipy.sparse.linalg as spla


def sliding_history(n_samples: int = 480, duration_s: float = 4.8) -> LoadHistory:
    """One contact sliding along Tool1's top edge (y = 0.17 m), pushing down and sideways."""
    t = np.linspace(0.0, duration_s, n_samples)
    x = np.linspace(-0.055, 0.055, n_samples)
    push = 12.0 + 6.0 * np.sin(2 * math.pi * t / 0.8)
    point = np.column_stack([x, np.full(n_samples, 0.17), np.zeros(n_samples)])
    force = np.column_stack([0.35 * push, -push, np.zeros(n_samples)])
    return LoadHistory.from_arrays(t, np.arange(n_samples), point, force)


def bending_history(n_samples: int = 480, duration_s: float = 4.8) -> LoadHistory:
    """Return :func:`sliding_history` with a normal force and the contact off the mid-plane."""
    base = sliding_history(n_samples, duration_s)
    t = base.time
    force, point = base.force.copy(), base.point.copy()
    force[:, 2] = 0.25 * np.hypot(force[:, 0], force[:, 1]) * np.sin(2 * math.pi * t / 1.6)
    point[:, 2] = 0.002 * np.sin(2 * math.pi * t / 2.4)
    return LoadHistory.from_arrays(t, base.sample, point, force)


def _rainflow_damage(vm: np.ndarray, material) -> np.ndarray:
    out = np.zeros(vm.shape[1])
    for e in range(vm.shape[1]):
        cyc = list(rainflow.extract_cycles(vm[:, e]))
        if cyc:
            arr = np.asarray([(c[0], c[1], c[2]) for c in cyc])
            out[e] = cycle_damage(arr[:, 0], arr[:, 1], arr[:, 2], material)
    return out


def _conditioned_measure(model: ToolModel, history: LoadHistory, s: np.ndarray) -> np.ndarray:
    """Apply the pipeline's conditioning (to the stresses) and measure: (T', E)."""
    c, _ = model.conditioning(history)
    if c is not None:
        s = apply_conditioning(c, s, axis=1)
    return model.element_measure.measure_of(s)


def _rul(damage: np.ndarray) -> float:
    d = float(damage.max())
    return 1.0 / d - 1.0 if d > 0 else math.inf


def naive(model: ToolModel, history: LoadHistory, n_solve: int) -> float:
    """Run (a): spsolve per sample (on the first n_solve samples), rainflow per element."""
    fea = model.basis.model
    kff = fea.K[fea.free][:, fea.free].tocsc()
    stresses = np.zeros((3, history.n_samples, model.mesh.n_elements))
    for t in range(history.n_samples):
        sel = history.sample == t
        f = fea.load_vector(model.mapper, history.point[sel, :2], history.force[sel, :2])
        u = np.zeros(fea.n_dof)
        if t < n_solve:
            u[fea.free] = spla.spsolve(kff, f[fea.free])
        else:
            u[fea.free] = fea.solve(f, check=False)[fea.free]
        stresses[:, t] = fea.stresses(u)
    series = _conditioned_measure(model, history, stresses)
    return _rul(_rainflow_damage(series, model.tool.material))


def library(model: ToolModel, history: LoadHistory) -> float:
    """Run (b): one splu factorisation, batched solve, rainflow per element."""
    fea = model.basis.model
    lu = spla.splu(fea.K[fea.free][:, fea.free].tocsc())
    f = np.zeros((fea.n_dof, history.n_samples))
    for t in range(history.n_samples):
        sel = history.sample == t
        f[:, t] = fea.load_vector(model.mapper, history.point[sel, :2], history.force[sel, :2])
    u = np.zeros_like(f)
    u[fea.free] = lu.solve(f[fea.free])
    s = (fea.S @ u).reshape(3, model.mesh.n_elements, -1).transpose(0, 2, 1)
    series = _conditioned_measure(model, history, s)
    return _rul(_rainflow_damage(series, model.tool.material))


def _time(fn: Callable[[], float], repeat: int) -> tuple:
    times: List[float] = []
    value = math.nan
    for _ in range(repeat):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), value


def run(tool: str = 'tool1', edges_mm=(None,), repeat_c: int = 50, subset: int = 0) -> None:
    """Print the table for each mesh size (None: the default mesh)."""
    history = sliding_history()
    print('per-episode RUL cost, %s, %d load samples, one contact sliding along an edge'
          % (tool, history.n_samples))
    print('BLAS threads: %s (OMP_NUM_THREADS / OPENBLAS_NUM_THREADS)'
          % (os.environ.get('OPENBLAS_NUM_THREADS') or os.environ.get('OMP_NUM_THREADS')
             or 'OpenBLAS default'))
    print('%8s %7s %10s %10s %10s %10s %9s %9s %11s %9s' % (
        'h (mm)', 'elems', '(a) s', '(b) s', '(c) ms', '(c) new ms', '(a)/(c)', '(b)/(c)',
        'max rel err', 'prep s'))
    for h in edges_mm:
        cfg = FeaConfig() if h is None else FeaConfig(mesh=MeshConfig.of_size(h / 1e3))
        t0 = time.perf_counter()
        model = ToolModel(load_tool(tool), cfg, cache_dir=None, precompute=h is None)
        prep = time.perf_counter() - t0
        estimate_rul(model, history)  # lazily computes rows for the touched nodes
        prep = time.perf_counter() - t0
        model.basis.model  # factorisation built, as (a) and (b) have theirs
        n_solve = history.n_samples if subset <= 0 or model.mesh.n_elements < 4000 else subset
        t_a, rul_a = _time(lambda: naive(model, history, n_solve), 1)
        # Scale the solve part of (a) when only a subset was solved.
        if n_solve < history.n_samples:
            t_lib, _ = _time(lambda: naive(model, history, 0), 1)
            t_a = t_lib + (t_a - t_lib) * history.n_samples / n_solve
        t_b, rul_b = _time(lambda: library(model, history), 1 if model.mesh.n_elements > 4000
                           else 3)
        t_c, rul_c = _time(lambda: estimate_rul(model, history).rul, repeat_c)

        def cold() -> float:
            model.forget_conditioning()
            return estimate_rul(model, history).rul
        t_new, rul_new = _time(cold, max(repeat_c // 5, 1))
        err = max(abs(rul_a - rul_c), abs(rul_b - rul_c), abs(rul_new - rul_c)) / abs(rul_c)
        print('%8s %7d %10.3f %10.3f %10.3f %10.3f %9.0f %9.0f %11.1e %9.2f%s' % (
            'default' if h is None else '%g' % h, model.mesh.n_elements, t_a, t_b, t_c * 1e3,
            t_new * 1e3, t_a / t_c, t_b / t_c, err, prep,
            '' if n_solve == history.n_samples else '  ((a): %d solves, scaled)' % n_solve))


def run_bending(tool: str = 'tool1', repeat: int = 10) -> None:
    """Print the plate model's cost beside the exact reference and plane stress."""
    from lifespan_fea.bending import damage_with_bending
    history = bending_history()
    plate = ToolModel(load_tool(tool), FeaConfig(model='plate'), cache_dir=None)
    plane = ToolModel(load_tool(tool), FeaConfig(), cache_dir=None)
    t_ref, exact = _time(lambda: damage_with_bending(plate, history), 1)
    t_plate, fast = _time(lambda: estimate_rul(plate, history), repeat)
    t_plane, flat = _time(lambda: estimate_rul(plane, history), repeat)
    d_ref = float(exact.combined.max())
    print('with bending (model plate), %s, %d samples, normal share %.2f'
          % (tool, history.n_samples, history.planar_fraction_dropped()))
    heads = ('reference s', 'plate (c) ms', 'ref/plate', 'plane (c) ms', 'plate/plane',
             'rel err')
    print('%12s %14s %12s %14s %12s %12s' % heads)
    print('%12.3f %14.1f %12.0f %14.1f %12.1f %12.1e' % (
        t_ref, t_plate * 1e3, t_ref / t_plate, t_plane * 1e3, t_plate / t_plane,
        abs(fast.max_damage - d_ref) / d_ref))
    print('RUL: plate %.4g, plane stress %.4g (the normal loads dropped); rainflow on %d '
          'of %d elements' % (fast.rul, flat.rul, fast.n_rainflow, plate.mesh.n_elements))


def main(argv=None) -> int:
    """Command-line entry (``lifespan-fea bench``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--tool', default='tool1')
    parser.add_argument('--scaling', action='store_true',
                        help='also run at about 8k and 32k elements (Tool1)')
    parser.add_argument('--bending', action='store_true',
                        help='also the plate model on the episode with normal loads')
    args = parser.parse_args(argv)
    sizes = [None, 1.8, 0.85] if args.scaling else [None]
    run(args.tool, sizes, subset=24)
    if args.bending:
        run_bending(args.tool)
    return 0
