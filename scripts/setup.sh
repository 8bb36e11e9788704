#!/usr/bin/env bash
# Create or refresh .venv at the repository root from PyPI and install the workspace packages
# into it (editable). Re-running is a no-op (a hash check) when nothing it depends on changed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PACKAGES=(a1_robot jump_planner jump_mpc joint_pd_bridge a1_sim_bridge a1_jump_bringup)
PYTHON=${PYTHON:-python3.11}
STAMP=.venv/.a1-jump-setup.sha256

want=$(for p in "${PACKAGES[@]}"; do cat "src/$p/setup.py" "src/$p/setup.cfg" "src/$p/package.xml"; done \
  | cat requirements.txt requirements.lock - | sha256sum | cut -d' ' -f1)
if [[ -x .venv/bin/python && -f $STAMP && "$(cat "$STAMP")" == "$want" ]]; then
  exit 0
fi

# requirements.lock pins wheels for CPython 3.11 (the ROS 2 Jazzy wheels are built for it).
is_python311() { "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; }
if [[ ! -x .venv/bin/python ]]; then
  if ! command -v "$PYTHON" >/dev/null || ! is_python311 "$PYTHON"; then
    echo "[setup] error: no Python 3.11 at '$PYTHON'; the pins are for Python 3.11: install" \
      "python3.11 (with its venv module) or set PYTHON to a Python 3.11 interpreter" >&2
    exit 1
  fi
  "$PYTHON" -m venv .venv
elif ! is_python311 .venv/bin/python; then
  echo "[setup] error: .venv is not Python 3.11 (the pins are for 3.11); remove .venv and rerun" >&2
  exit 1
fi
echo "[setup] creating/updating .venv with $(.venv/bin/python --version)" >&2
.venv/bin/python -m pip install --quiet --disable-pip-version-check \
  -r requirements.txt -c requirements.lock
editable=()
for p in "${PACKAGES[@]}"; do editable+=(-e "src/$p"); done
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
  "${editable[@]}"
# setup.cfg's [develop] script_dir puts each node in .venv/lib/<pkg>/ (the ROS layout that
# `ros2 run` expects); expose them on the venv's PATH as well, and drop links left from
# executables that no longer exist.
for link in .venv/bin/*; do
  if [[ -L $link && ! -e $link && "$(readlink "$link")" == ../lib/* ]]; then rm -f "$link"; fi
done
for p in "${PACKAGES[@]}"; do
  for exe in .venv/lib/"$p"/*; do
    [[ -f $exe ]] && ln -sf "../lib/$p/$(basename "$exe")" ".venv/bin/$(basename "$exe")"
  done
done
echo "$want" > "$STAMP"
echo "[setup] done" >&2
