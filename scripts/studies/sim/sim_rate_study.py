"""
How the tool's RUL depends on the physics rate, raw and with window-averaged loads.

Prints the table of ``lifespan_bringup_py.rate_study`` for Tool1 (seed 0), for the
pipeline before load conditioning and for the conditioned default. The same
study runs as a slow test (``make test-slow``). Run: env/run.sh python
scripts/studies/sim/sim_rate_study.py  (about 20 s with a warm FEA cache)
"""

from lifespan_bringup_py.rate_study import print_table, study
from lifespan_fea.conditioning import ConditioningConfig
from lifespan_fea.rul import FeaConfig, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_tools.tool import load_tool


def main() -> None:
    tool = load_tool('tool1')
    for title, config in (
            ('raw samples, von Mises (the pipeline before load conditioning)',
             FeaConfig(conditioning=ConditioningConfig(mode='raw'), measure='von_mises')),
            ('conditioned, signed stress (the default)', FeaConfig())):
        print('Tool1, one-episode RUL (executions), seed 0: %s' % title)
        print_table(study('tool1', ToolModel(tool, config, cache_dir=default_cache_dir())))


if __name__ == '__main__':
    main()
