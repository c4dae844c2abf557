#!/usr/bin/env bash
# Refresh the lock files from pyproject.toml's ranges (needs uv: `pip install uv`).
#   bash scripts/lock.sh            # keep every pin the ranges still allow, add what is new
#   bash scripts/lock.sh --upgrade  # the newest release each range allows
# requirements/test.lock (the project, its test and Ray extras, and the build backend) is resolved
# first; requirements/run.lock (the project alone) is then held to the same versions, so both
# installs agree. Both are resolved for CPython 3.11 on Linux, every version with its hashes.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v uv >/dev/null 2>&1 || { echo "lock: needs uv (pip install uv)" >&2; exit 2; }
args=(--quiet --generate-hashes --universal --python-version 3.11 --no-header --annotation-style line)
[ "${1:-}" = "--upgrade" ] && args+=(--upgrade)
echo "setuptools>=77,<85" > requirements/build.in
uv pip compile "${args[@]}" pyproject.toml requirements/build.in --extra test --extra ray \
  -o requirements/test.lock
uv pip compile "${args[@]}" pyproject.toml requirements/build.in -c requirements/test.lock \
  -o requirements/run.lock
echo "lock: requirements/test.lock and requirements/run.lock written"
