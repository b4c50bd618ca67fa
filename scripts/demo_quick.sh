#!/usr/bin/env bash
# The quick scripted pipeline (`make demo-quick`, about a minute): scripted strategies through
# sim_node and fea_node, reference pushes and heat-maps of every built-in tool, a damage
# ledger. No learning.
set -euo pipefail
cd "$(dirname "$0")/.."
python scripts/demo.py "$@"
