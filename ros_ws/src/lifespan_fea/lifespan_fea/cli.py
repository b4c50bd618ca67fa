"""
``lifespan-fea``: the tool library and the RUL pipeline from the command line.

  lifespan-fea list                      built-in tools
  lifespan-fea show TOOL [-o PNG]        picture of the mesh and thickness
  lifespan-fea estimate TOOL HISTORY     RUL and pictures for a .npz / .json load history
  lifespan-fea bench [--scaling] [--bending]  the per-episode cost benchmark
  lifespan-fea calibrate LOG [LOG ...]   Basquin a (and b) from trials whose tool broke

TOOL is a built-in id or a tool YAML path; HISTORY formats are described in
:mod:`lifespan_tools.history`.
"""

import argparse
import json
import math
import pathlib
import sys

from lifespan_fea import bench, calibrate, plots
from lifespan_fea.mesh import MeshConfig
from lifespan_fea.rul import estimate_rul, FeaConfig, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_tools.atomic import atomic_write
from lifespan_tools.cli import command
from lifespan_tools.history import HistoryError, load_history
from lifespan_tools.tool import builtin_tool_ids, load_tool, ToolFileError


def _model(args) -> ToolModel:
    cfg = FeaConfig(mesh=MeshConfig.of_size(args.mesh_size))
    cache = None if args.no_cache else pathlib.Path(args.cache_dir or default_cache_dir())
    return ToolModel(load_tool(args.tool), cfg, cache)


def cmd_list(args) -> int:
    for tool_id in builtin_tool_ids():
        tool = load_tool(tool_id)
        print('%-15s area %6.1f cm2, %d regions, %d cutouts, thickness %s mm'
              % (tool_id, tool.solid.area * 1e4, len(tool.regions), len(tool.cutouts),
                 sorted({round(r.thickness_m * 1e3, 2) for r in tool.regions})))
    return 0


def cmd_show(args) -> int:
    tool = load_tool(args.tool)
    from lifespan_fea.mesh import mesh_tool
    mesh = mesh_tool(tool, MeshConfig.of_size(args.mesh_size))
    out = pathlib.Path(args.output or '%s_mesh.png' % tool.name)
    plots.plot_mesh(tool, mesh, out)
    from lifespan_fea.modal import natural_frequencies
    f = natural_frequencies(mesh, tool.material, 3)
    print('%s: %d elements, %d nodes, %d clamped -> %s'
          % (tool.name, mesh.n_elements, len(mesh.nodes), int(mesh.clamped.sum()), out))
    print('in-plane natural frequencies (mount clamped): f1 %.1f Hz, f2 %.1f Hz, f3 %.1f Hz;'
          ' low-pass cutoff at most f1/4 = %.1f Hz' % (f[0], f[1], f[2], f[0] / 4))
    return 0


def cmd_estimate(args) -> int:
    model = _model(args)
    history = load_history(pathlib.Path(args.history))
    result = estimate_rul(model, history, full_map=True)
    out = pathlib.Path(args.output_dir)
    pictures = plots.episode_figures(model, history, result.element_damage,
                                     out / model.tool.name, model.tool.name)
    summary = {
        'tool': model.tool.name, 'elements': model.mesh.n_elements,
        'samples': history.n_samples, 'contacts': int(len(history.sample)),
        'rul': result.rul if math.isfinite(result.rul) else None,
        'max_damage': result.max_damage,
        'conditioning': '%s, cutoff %.3g Hz' % (model.config.conditioning.mode,
                                                model.cutoff_hz),
        'stress_measure': model.config.measure,
        'weakest_point_m': list(result.weakest_point),
        'out_of_plane_force_fraction': result.out_of_plane_fraction,
        'pictures': [str(p) for p in pictures],
    }
    print(json.dumps(summary, indent=2))
    return 0


def cmd_bench(args) -> int:
    return bench.main(['--tool', args.tool] + (['--scaling'] if args.scaling else [])
                      + (['--bending'] if args.bending else []))


def cmd_calibrate(args) -> int:
    if args.broke_after is not None:
        trials = [calibrate.anchored_trial(p, load_tool, args.broke_after) for p in args.logs]
    else:
        trials = [calibrate.read_trial_log(p, load_tool) for p in args.logs]
    for t in trials:
        print('%-40s %5d executions, summed damage %.3g, a for D = 1: %.3g, S_eq %.3g MPa'
              % (t.label, t.executions, t.damage, t.fitted_a, t.equivalent_range / 1e6))
    fit = calibrate.calibrate(trials)
    print('fitted: basquin_a %.4g, basquin_b %.4g (%s), spread %.2f dex over %d trial(s)'
          % (fit.basquin_a, fit.basquin_b, 'fitted' if fit.b_fitted else 'kept',
             fit.spread_dex, fit.trials))
    if args.output:
        base = load_tool(args.base_tool or trials[0].tool).material
        text = calibrate.materials_text(args.name, base, fit, [t.label for t in trials])
        atomic_write(pathlib.Path(args.output), text)
        print('wrote %s (material %r): name it in a tool file with material: %s and '
              'materials_file: %s' % (args.output, args.name, args.name, args.output))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='lifespan-fea', description=__doc__.splitlines()[1])
    sub = parser.add_subparsers(dest='command', required=True)
    sub.add_parser('list', help='built-in tools').set_defaults(func=cmd_list)

    def common(p):
        p.add_argument('tool', help='built-in id or tool YAML path')
        p.add_argument('--mesh-size', type=float, default=MeshConfig().max_edge_m,
                       help='target element edge length, m (default %(default)s)')

    show = sub.add_parser('show', help='picture of the mesh and thickness')
    common(show)
    show.add_argument('-o', '--output', help='PNG path (default TOOL_mesh.png)')
    show.set_defaults(func=cmd_show)

    est = sub.add_parser('estimate', help='RUL and pictures for a load history')
    common(est)
    est.add_argument('history', help='.npz or .json load history')
    est.add_argument('-o', '--output-dir', default='.', help='folder for the PNGs')
    est.add_argument('--cache-dir', help='unit-response cache (default ~/.cache/lifespan_fea)')
    est.add_argument('--no-cache', action='store_true', help='do not read or write the cache')
    est.set_defaults(func=cmd_estimate)

    b = sub.add_parser('bench', help='per-episode RUL cost: naive vs library vs ours')
    b.add_argument('--tool', default='tool1')
    b.add_argument('--scaling', action='store_true', help='also about 8k and 32k elements')
    b.add_argument('--bending', action='store_true',
                   help='also the plate model on an episode with normal loads')
    b.set_defaults(func=cmd_bench)

    cal = sub.add_parser('calibrate', help='Basquin a (and b) from trials whose tool broke')
    cal.add_argument('logs', nargs='+', help='lifespan-trial logs (JSON lines)')
    cal.add_argument('-o', '--output', help='materials YAML to write')
    cal.add_argument('--name', default='calibrated', help='material name in the file')
    cal.add_argument('--broke-after', type=int, metavar='N',
                     help='the tool of these logs broke after N executions elsewhere (e.g. '
                          "the paper's 844 on the real robot): each log's damage per "
                          'execution times N; the logs need not have broken')
    cal.add_argument('--base-tool', help="tool whose material's other values are kept "
                                         "(default: the first log's tool)")
    cal.set_defaults(func=cmd_calibrate)
    return parser


@command('lifespan-fea')
def main(argv=None) -> int:
    """Entry point of the ``lifespan-fea`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ToolFileError, HistoryError, ValueError, OSError) as exc:
        print('lifespan-fea: error: %s' % exc, file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
