#!/usr/bin/env bash
# Rewrite planner/kernel.py's SOURCES_DIGEST after an edit of the planner's other kernel files
# (numba keys the cache of planner.kernel.steps on kernel.py alone).
set -euo pipefail
cd "$(dirname "$0")/.."
digest=$(cat planner/kernel_geometry.py planner/kernel_hard.py planner/kernel_layout.py | sha256sum | cut -c1-16)
sed -i "s/^SOURCES_DIGEST = \".*\"/SOURCES_DIGEST = \"$digest\"/" planner/kernel.py
echo "SOURCES_DIGEST = $digest"
