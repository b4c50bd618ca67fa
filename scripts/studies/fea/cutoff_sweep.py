"""
Cutoff sweep of the load conditioning (the table in docs/results/fea_studies).

For each scripted strategy of a tool (seed 0), the median log10 D of one episode at
240 Hz physics and its change at 960 Hz, for low-pass cutoffs from 0.5 to 10 Hz.
Run: env/run.sh python scripts/studies/fea/cutoff_sweep.py [TOOL]
(about 15 s with a warm FEA cache)
"""

import sys

from lifespan_fea.conditioning import ConditioningConfig
from lifespan_fea.rul import estimate_rul, FeaConfig, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_tools.tool import load_tool
import numpy as np
from rul_convergence import make_env, strategies

CUTOFFS_HZ = (0.5, 1.0, 2.0, 3.0, 5.0, 10.0)


def main() -> None:
    tool_id = sys.argv[1] if len(sys.argv) > 1 else 'tool1'
    tool = load_tool(tool_id)
    models = {c: ToolModel(tool, FeaConfig(conditioning=ConditioningConfig(cutoff_hz=c)),
                           cache_dir=default_cache_dir()) for c in CUTOFFS_HZ}
    histories = {}
    for hz in (240.0, 960.0):
        for task, name, run in strategies(tool_id):
            env = make_env(task, tool_id, hz)
            histories[(name, hz)] = run(env, 0)
            env.close()
    print('%s: log10 D at 240 Hz (change at 960 Hz), per cutoff' % tool_id)
    print('%-32s' % 'strategy' + ''.join('%15s' % ('%g Hz' % c) for c in CUTOFFS_HZ))
    for name in dict.fromkeys(k[0] for k in histories):
        cells = []
        for c in CUTOFFS_HZ:
            a, b = (np.log10(estimate_rul(models[c], histories[(name, hz)]).max_damage)
                    for hz in (240.0, 960.0))
            cells.append('%7.2f (%+.2f)' % (a, b - a))
        print('%-32s' % name + ''.join('%15s' % c for c in cells))


if __name__ == '__main__':
    main()
