#!/usr/bin/env bash
# Set up uavform on a bare Debian/Ubuntu machine: the Mesa EGL libraries MuJoCo renders through
# (when missing), Xvfb and GLX for `uavform view` on a machine without a desktop (its test runs
# the viewer under Xvfb), python3-venv (when missing), and a virtual environment .venv with the
# project.
#   bash scripts/setup.sh          # the project
#   bash scripts/setup.sh --test   # the project with its test and Ray extras
set -euo pipefail
cd "$(dirname "$0")/.."
extras=""
if [ "${1:-}" = "--test" ]; then extras="[test,ray]"; fi

need=()
if command -v dpkg >/dev/null 2>&1; then
  for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 xvfb libgl1 libglx-mesa0; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
  python3 -c "import ensurepip, venv" >/dev/null 2>&1 || need+=("python3-venv")
fi
if [ "${#need[@]}" -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "setup: installing Debian packages: ${need[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
# the exact versions (and hashes) CI tests, from the lock; then the project itself, nothing more
# (`bash scripts/lock.sh` refreshes the locks from pyproject.toml's ranges; UAVFORM_UNLOCKED=1
# installs the newest releases the ranges allow instead, for trying a new MuJoCo or numba)
lock=requirements/run.lock
if [ -n "$extras" ]; then lock=requirements/test.lock; fi
if [ -n "${UAVFORM_UNLOCKED:-}" ]; then
  echo "setup: UAVFORM_UNLOCKED set: the newest releases pyproject.toml's ranges allow, not the lock"
  .venv/bin/python -m pip install -q -e ".${extras}"
else
  .venv/bin/python -m pip install -q --require-hashes --no-deps -r "$lock"
  .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
fi
# numba's compile of the planner's and the flight's kernels into its cache (__pycache__ beside
# them), once here rather than in the first run (about 9 s; a failure only defers it to that run)
.venv/bin/python -m harness.jit_warm planner flight || echo "setup: numba's cache not warmed"
echo "setup: ready (.venv/bin/uavform)"
