#!/usr/bin/env bash
# make demo: the headless teaching demo on a private, localhost-only ROS domain.
# Extra arguments go to `demo` (demo --help lists them), e.g.
#   make demo DEMO_ARGS="--teacher keyboard --viewer"
set -euo pipefail
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 101 ))}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
echo "demo: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery on localhost only"
exec demo --out "${DEMO_OUT:-report}" "$@"
