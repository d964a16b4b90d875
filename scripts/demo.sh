#!/usr/bin/env bash
# The demo: two ROS 2 processes exchange taspl_msgs over real DDS on a private,
# localhost-only domain, and the round-trip latency is printed.
set -euo pipefail
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 101 ))}"
echo "demo: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery on localhost only"
dds_roundtrip echo &
echo_pid=$!
trap 'kill -INT $echo_pid 2>/dev/null; wait $echo_pid 2>/dev/null || true' EXIT
dds_roundtrip ping --count "${DEMO_COUNT:-2000}" --rate 500
