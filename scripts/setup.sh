#!/usr/bin/env bash
# Create or refresh .venv at the repository root from PyPI and install the workspace packages
# into it (editable). Re-running is a no-op (a hash check) when nothing it depends on changed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PACKAGES=(a1_robot jump_planner jump_mpc joint_pd_bridge a1_sim_bridge a1_jump_bringup)
PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null || PYTHON=python3
STAMP=.venv/.a1-jump-setup.sha256

want=$(for p in "${PACKAGES[@]}"; do cat "src/$p/setup.py" "src/$p/setup.cfg" "src/$p/package.xml"; done \
  | cat requirements.txt requirements.lock - | sha256sum | cut -d' ' -f1)
if [[ -x .venv/bin/python && -f $STAMP && "$(cat "$STAMP")" == "$want" ]]; then
  exit 0
fi

echo "[setup] creating/updating .venv with $($PYTHON --version)" >&2
[[ -x .venv/bin/python ]] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check \
  -r requirements.txt -c requirements.lock
editable=()
for p in "${PACKAGES[@]}"; do editable+=(-e "src/$p"); done
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
  "${editable[@]}"
# setup.cfg's [develop] script_dir puts each node in .venv/lib/<pkg>/ (the ROS layout that
# `ros2 run` expects); expose them on the venv's PATH as well.
for p in "${PACKAGES[@]}"; do
  for exe in .venv/lib/"$p"/*; do
    [[ -f $exe ]] && ln -sf "../lib/$p/$(basename "$exe")" ".venv/bin/$(basename "$exe")"
  done
done
echo "$want" > "$STAMP"
echo "[setup] done" >&2
