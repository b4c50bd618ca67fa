#!/usr/bin/env bash
# Benchmarks, run inside the project's environment by `make bench`. Prints figures only.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(uname -m), Python $(python -c 'import platform; print(platform.python_version())')"
# One BLAS thread, as the graph's nodes run (main_job, reproduce): both cores are shared.
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
env/ros2-run lifespan_fea lifespan-fea bench --scaling --bending
env/run.sh python scripts/sim_bench.py
env/run.sh python scripts/bench_fea_episodes.py
