#!/usr/bin/env bash
# Set up if needed, then run the main job: Case I on the stepping stones in the node graph
# (sim_node, pd_node, mpc_node, gait_library_node as separate processes; `a1-jump run`).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
exec .venv/bin/a1-jump run --course config/courses/case1.yaml "$@"
