#!/usr/bin/env bash
# Set up simxr on a fresh Debian/Ubuntu machine (Python >= 3.10, run as root).
#   bash scripts/setup.sh          # the toolkit (with projectaria-tools, for ADT and Aria calibrations)
#   bash scripts/setup.sh --dev    # plus the test dependencies (Chromium, for the report's browser test; Node packages)
# Order matters: torch first (the pinned CPU build, so no CUDA build is pulled
# in), then the project, then PyOpenGL >= 3.1.5 over pyrender's pin (its
# OSMesa backend needs OSMesaCreateContextAttribs).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
EXTRAS="[aria]"
[[ "${1:-}" == "--dev" ]] && EXTRAS="[dev]"

if command -v apt-get >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  # OSMesa/EGL for headless rendering (Mesa's EGL also runs on the CPU), ffmpeg for previews.
  apt-get install -y -qq --no-install-recommends libosmesa6 libgl1 libegl1 libegl-mesa0 libglu1-mesa ffmpeg >/dev/null
  # headless Chromium opens the report's page in tests/simxr_bench/report/test_media.py (Debian's package; Ubuntu's is a snap stub)
  if [[ "${1:-}" == "--dev" ]]; then
    apt-get install -y -qq --no-install-recommends chromium >/dev/null
  fi
fi
# constraints.txt: the tested versions of what changes numbers (mujoco, torch, anny, pyrender, ...)
"$PY" -m pip install -q --disable-pip-version-check "torch==2.13.0"
"$PY" -m pip install -q --disable-pip-version-check -c constraints.txt -e ".${EXTRAS}"
"$PY" -m pip install -q --disable-pip-version-check --no-deps "PyOpenGL==3.1.10"
# --dev: the Node packages of tests/simxr_data/shards/test_foxglove_client.py (the MCAP and protobuf libraries
# Foxglove uses, exactly as tests/node/package-lock.json pins them)
if [[ "${1:-}" == "--dev" ]]; then
  if ! command -v npm >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
  fi
  npm ci --prefix tests/node --ignore-scripts --no-audit --no-fund --loglevel=error
fi
echo "simxr set up: $("$PY" -c 'import simxr_data, torch; print("torch", torch.__version__)')"
