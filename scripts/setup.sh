#!/usr/bin/env bash
# Set-up of TaSPL-ROS in two stages, each run by `make` only when stale:
#   scripts/setup.sh venv    .venv with the pinned requirements.txt
#   scripts/setup.sh build   colcon build of ros2_ws
# A stage marks itself done (.venv/.setup-ok, ros2_ws/install/.build-ok) only
# after it succeeded, so an interrupted or failed set-up is never taken for a
# good one: env.sh and make both refuse it and the next `make setup` redoes it.
set -euo pipefail
TASPL_ROOT="$(cd "$(dirname "$0")/.." && pwd)"
if [ -z "${PYTHON:-}" ]; then
  PYTHON=python3.11
  command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
fi
# Overridable so tests can exercise failures without touching the real set-up.
venv="${TASPL_VENV:-$TASPL_ROOT/.venv}"
ws="${TASPL_WS:-$TASPL_ROOT/ros2_ws}"
step=""

begin() { step="$1"; echo "==> setup: $1"; }
fail() {
  echo >&2
  echo "setup FAILED at step '$step': $1" >&2
  echo "Nothing was marked as set up; fix the cause and run 'make setup' again." >&2
  exit 1
}
need() { command -v "$1" >/dev/null 2>&1 || fail "'$1' not found. $2"; }

stage_venv() {
  rm -f "$venv/.setup-ok"
  begin "check Python"
  need "$PYTHON" "Install Python 3.11 with venv (Debian: apt-get install python3 python3-venv python3-dev)."
  "$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
    || fail "$PYTHON is $("$PYTHON" -V 2>&1); the ROS 2 Jazzy wheels need Python 3.11. Set PYTHON=/path/to/python3.11."
  "$PYTHON" -c 'import ensurepip, venv' 2>/dev/null \
    || fail "$PYTHON lacks venv/ensurepip (Debian: apt-get install python3-venv)."

  begin "create the virtual environment .venv"
  if [ -x "$venv/bin/python" ] && ! "$venv/bin/python" -c 'import sys' 2>/dev/null; then
    rm -rf "$venv"  # a venv whose interpreter no longer runs (moved, Python upgraded)
  fi
  [ -x "$venv/bin/python" ] || "$PYTHON" -m venv "$venv" || fail "'$PYTHON -m venv $venv' failed."

  begin "install the pinned Python packages (requirements.txt)"
  echo "    (the first time this downloads about 1 GB and takes a few minutes)"
  PIP_DISABLE_PIP_VERSION_CHECK=1 "$venv/bin/python" -m pip install --no-input --quiet \
    -r "$TASPL_ROOT/requirements.txt" \
    || fail "pip could not install requirements.txt. If it could not reach the package index, check \
your network or proxy (pip honours HTTPS_PROXY and PIP_INDEX_URL); if a package failed to compile, \
check that gcc/g++ and the Python headers are installed. pip's own message is above."
  sha256sum "$TASPL_ROOT/requirements.txt" > "$venv/.setup-ok"
}

stage_build() {
  rm -f "$ws/install/.build-ok"
  begin "check the build tools"
  need cmake "Install CMake >= 3.16 (Debian: apt-get install cmake)."
  need c++ "Install a C++ compiler (Debian: apt-get install g++)."
  need cc "Install a C compiler (Debian: apt-get install gcc)."
  [ -f "$venv/.setup-ok" ] || fail "the virtual environment is not set up; run 'make setup'."

  begin "colcon build of ros2_ws"
  export TASPL_ROOT
  . "$TASPL_ROOT/scripts/ros_env.sh"
  cd "$ws"
  colcon build --symlink-install --event-handlers console_direct- \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$venv/bin/python" \
    || fail "colcon build failed; the log of the failing package is under $ws/log/latest_build/."
  date -u +%FT%TZ > install/.build-ok
}

case "${1:-}" in
  venv) stage_venv ;;
  build) stage_build ;;
  *) echo "usage: $0 venv|build" >&2; exit 2 ;;
esac
