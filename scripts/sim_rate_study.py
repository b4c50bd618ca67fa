"""
How the tool's RUL depends on the physics rate, raw and with window-averaged loads.

Prints the table of ``lifespan_bringup_py.rate_study`` for Tool1 (seed 0). The same
study runs as a slow test (``make test-slow``). Run: env/run.sh python
scripts/sim_rate_study.py  (about 20 s with a warm FEA cache)
"""

from lifespan_bringup_py.rate_study import print_table, study
from lifespan_fea.rul import ToolModel


def main() -> None:
    print('Tool1, one-episode RUL (executions), seed 0')
    print_table(study('tool1', ToolModel.from_id('tool1')))


if __name__ == '__main__':
    main()
