"""
Plot the door diagnosis runs (scripts/studies/sim/door_diagnosis.py): success per 1,500 steps.

Usage: ``env/run.sh python scripts/studies/sim/door_diagnosis_plot.py out/door_diagnosis
docs/policy/door_diagnosis.png``. One line per run file ``VARIANT_TOOL_sSEED.jsonl``,
labelled with its deterministic evaluation at the end.
"""

import json
import pathlib
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def main(folder: str, out: str) -> None:
    runs = sorted(pathlib.Path(folder).glob('*.jsonl'))
    tools = sorted({p.stem.split('_')[-2] for p in runs})
    fig, axes = plt.subplots(1, len(tools), figsize=(6.5 * len(tools), 4.2), squeeze=False)
    for ax, tool in zip(axes[0], tools):
        for path in runs:
            if path.stem.split('_')[-2] != tool:
                continue
            rows = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
            curve = [r for r in rows if 'timesteps' in r]
            final = [r for r in rows if 'eval_success' in r]
            if not curve:
                continue
            label = path.stem.replace('_' + tool, '')
            if final:
                label += ' (eval %.0f%%)' % (100 * final[0]['eval_success'])
            style = '-' if label.startswith('horizon') else '--'
            ax.plot([r['timesteps'] for r in curve], [r['success'] for r in curve], style,
                    label=label)
        ax.set_title('Door-Opening %s: success of the training episodes' % tool)
        ax.set_xlabel('steps')
        ax.set_ylabel('success per 1,500 steps')
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7)
    fig.tight_layout()
    pathlib.Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


if __name__ == '__main__':
    main(*sys.argv[1:3])
