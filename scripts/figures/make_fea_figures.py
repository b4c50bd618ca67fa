"""
Heat-maps of the four tools under a front push and a side push, for docs/fea/.

Uses the reference pushes of :mod:`lifespan_fea.pushes` (15 N peak, 480 samples) and
writes, per tool and push, the von Mises stress at the peak sample and the RUL map, plus
docs/fea/README.md with a table of the RULs.
Run: env/run.sh python scripts/figures/make_fea_figures.py
"""

import pathlib

from lifespan_fea import plots
from lifespan_fea.pushes import push_history
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_fea.service import default_cache_dir

OUT = pathlib.Path(__file__).resolve().parents[2] / 'docs' / 'fea'
TOOLS = ['tool1', 'tool2', 'tool3', 'tool4', 'tool1_notched', 'tool2_notched']
HEADER = """Each tool under the two reference pushes of `lifespan_fea.pushes` (15 N peak with
stick-slip pulsation, 480 load samples, the contact sliding 1 cm along the face): a **front
push** on the top of the head (force along -y) and a **side push** on the side face farther
from the mount axis. For each: von Mises stress at the most stressed sample, and the
per-element RUL on a log scale, with the weakest element marked. Regenerate with
`env/run.sh python scripts/figures/make_fea_figures.py`. Default mesh (3.5 mm, graded to 0.7 mm at
outline corners). Absolute RULs depend on the assumed S-N curve and on mesh resolution (see
the lifespan_fea README): compare strategies, not absolute lives."""


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    rows = []
    for tool_id in TOOLS:
        model = ToolModel.from_id(tool_id, cache_dir=default_cache_dir())
        plots.plot_mesh(model.tool, model.mesh, OUT / ('%s_mesh.png' % tool_id))
        ruls = {}
        for side in ('front', 'side'):
            history = push_history(model.tool, side)
            result = estimate_rul(model, history, full_map=True)
            ruls[side] = result
            pics = plots.episode_figures(model, history, result.element_damage,
                                         OUT / ('%s_%s' % (tool_id, side)),
                                         '%s, %s push' % (tool_id, side))
            (pics[1]).unlink()       # the damage map repeats the RUL map; keep two per push
        f, s = ruls['front'], ruls['side']
        rows.append('| %s | %d | %.3g | (%.0f, %.0f) | %.3g | (%.0f, %.0f) | %.3g |' % (
            tool_id, model.mesh.n_elements, f.rul, f.weakest_point[0] * 1e3,
            f.weakest_point[1] * 1e3, s.rul, s.weakest_point[0] * 1e3,
            s.weakest_point[1] * 1e3, max(f.rul, s.rul) / min(f.rul, s.rul)))
    table = '\n'.join(['| tool | elements | front-push RUL | weakest (mm) | side-push RUL '
                       '| weakest (mm) | ratio |', '|---|---|---|---|---|---|---|'] + rows)
    (OUT / 'README.md').write_text(readme(table))
    print(table)


def readme(table: str) -> str:
    lines = ['# FEA heat-maps of the built-in tools', '', HEADER, '', table, '']
    for t in TOOLS:
        lines += ['## %s' % t, '',
                  '| mesh | front push: stress | front push: RUL | side push: stress '
                  '| side push: RUL |', '|---|---|---|---|---|',
                  '| ![](%s_mesh.png) | ![](%s_front_stress.png) | ![](%s_front_rul.png) '
                  '| ![](%s_side_stress.png) | ![](%s_side_rul.png) |' % ((t,) * 5), '']
    return '\n'.join(lines)


if __name__ == '__main__':
    main()
