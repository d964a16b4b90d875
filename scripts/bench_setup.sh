#!/usr/bin/env bash
# Times a fresh `make setup` in a clean clone of this repository's HEAD, then
# the second, no-op `make setup`, then a clean rebuild of the workspace alone.
# pip's download cache is whatever this machine has: say so with the figures.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
git clone -q "$root" "$work/taspl"
cd "$work/taspl"
t() { local s=$SECONDS; "$@" > "$work/log" 2>&1 || { cat "$work/log"; exit 1; }; echo $((SECONDS - s)); }
fresh=$(t make setup)
noop=$(t make setup)
rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
build=$(t make setup)
echo "fresh make setup:        ${fresh} s"
echo "second make setup:       ${noop} s"
echo "workspace build (colcon): ${build} s"
