#!/usr/bin/env bash
# Regenerate requirements.lock: resolve requirements.txt into a fresh Python 3.11 venv and write
# the whole installed set (pip, setuptools and wheel included; no workspace packages).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
PYTHON=${PYTHON:-python3.11}
fresh=$(mktemp -d)
trap 'rm -rf "$fresh"' EXIT
"$PYTHON" -m venv "$fresh"
"$fresh/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt
"$fresh/bin/python" -m pip freeze --all --exclude-editable > requirements.lock
echo "[lock] wrote requirements.lock ($(wc -l < requirements.lock) packages)" >&2
