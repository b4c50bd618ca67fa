"""
Heat-maps of the four tools under a front push and a side push, for docs/fea/.

Uses the reference pushes of :mod:`lifespan_fea.pushes` (15 N peak, 480 samples) and
writes, per tool and push, the von Mises stress at the peak sample and the RUL map, plus
a table of the RULs (docs/fea/README.md). Run: env/run.sh python scripts/make_fea_figures.py
"""

import pathlib

from lifespan_fea import plots
from lifespan_fea.pushes import push_history
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_fea.service import default_cache_dir

OUT = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'fea'
TOOLS = ['tool1', 'tool2', 'tool3', 'tool4', 'tool1_notched', 'tool2_notched']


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
    (OUT / 'rul_table.md').write_text(table + '\n')
    print(table)


if __name__ == '__main__':
    main()
