#!/usr/bin/env bash
# Set up if needed, then run the main job: the simulated stepping-stone run of Case I.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
exec .venv/bin/a1-jump sim-course --course config/courses/case1.yaml "$@"
