#!/usr/bin/env bash
# Benchmarks, run inside the project's environment by `make bench`. Prints figures only.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(uname -m), Python $(python -c 'import platform; print(platform.python_version())')"
env/ros2-run lifespan_fea lifespan-fea bench --scaling
env/run.sh python scripts/sim_bench.py
