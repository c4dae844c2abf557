#!/usr/bin/env bash
# Rewrite the SOURCES_DIGEST of each cached kernel module after an edit of the files its kernels
# compile in: numba keys the cache of a kernel on its own file alone (planner.kernel.steps,
# flight.loop_kernel.run, contract.hermite.hermite_many). The digest is the sha256 of the
# files of the module's SOURCES, concatenated in that order, its first 16 hex digits
# (tests/test_layout_kernels.py checks it).
set -euo pipefail
cd "$(dirname "$0")/.."
for module in $(grep -l '^SOURCES_DIGEST = ' planner/*.py flight/*.py); do
    mapfile -t sources < <(python3 -c 'import ast, sys
tree = ast.parse(open(sys.argv[1]).read())
for node in tree.body:
    if isinstance(node, ast.Assign) and [t.id for t in node.targets if isinstance(t, ast.Name)] == ["SOURCES"]:
        print("\n".join(ast.literal_eval(node.value)))' "$module")
    [ "${#sources[@]}" -gt 0 ] || { echo "no SOURCES in $module" >&2; exit 1; }
    digest=$(cat "${sources[@]}" | sha256sum | cut -c1-16)
    sed -i "s/^SOURCES_DIGEST = \".*\"/SOURCES_DIGEST = \"$digest\"/" "$module"
    echo "$module: SOURCES_DIGEST = $digest (${sources[*]})"
done
