#!/usr/bin/env bash
# Benchmarks, run inside the project's environment by `make bench`. Prints figures only.
# Every benchmark of the project is here; each prints ours beside the naive or library
# approach in one run. BENCH_QUICK=1 runs each at a small size (a check that they run).
set -euo pipefail
cd "$(dirname "$0")/../.."
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(uname -m), Python $(python -c 'import platform; print(platform.python_version())')"
# One BLAS thread, as the graph's nodes run (main_job, reproduce): both cores are shared.
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
quick=${BENCH_QUICK:-0}
B=scripts/bench
if [ "$quick" = 1 ]; then
    env/run.sh python $B/bench_monitor.py --moves 4
    env/run.sh python $B/bench_sac_update.py --updates 50
    env/run.sh python $B/bench_service_calls.py --calls 50
    exit 0
fi
env/ros2-run lifespan_fea lifespan-fea bench --scaling --bending
env/run.sh python $B/sim_bench.py
env/run.sh python $B/bench_fea_episodes.py
env/run.sh python $B/bench_monitor.py
env/run.sh python $B/bench_sac_update.py
env/run.sh python $B/bench_service_calls.py
env/run.sh python $B/bench_learning.py
# The training budget (minutes: both set-ups of a door run from nothing, 300 episodes).
env/run.sh python $B/bench_budget.py --task door_opening --episodes 300 --out out/bench_budget
