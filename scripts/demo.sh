#!/usr/bin/env bash
# The main job, run inside the project's environment by `make demo`.
# Grows with the project: today it runs the FEA/RUL pipeline end to end through fea_node.
set -euo pipefail
cd "$(dirname "$0")/.."
python scripts/demo.py "$@"
