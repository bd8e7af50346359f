#!/usr/bin/env bash
# Run CI the way it runs after a session: .ci/run on a clean clone beside this checkout,
# so ../shared resolves as it does in CI.  Usage: tools/ci-check.sh [DIR] (default ../ci-check)
set -euo pipefail
top=$(git rev-parse --show-toplevel)
dir=${1:-"$top/../ci-check"}
rm -rf "$dir"
git clone -q "$top" "$dir"
cd "$dir"
start=$(date +%s)
bash .ci/run
echo "ci-check: passed in $(( $(date +%s) - start )) s"
