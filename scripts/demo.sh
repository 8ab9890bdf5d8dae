#!/usr/bin/env bash
# The main job on a fresh machine: set up (idempotent), then run the demo on the bundled bag.
# Extra arguments go to `demo` (e.g. --duration 60, --method dist, --bag my_bag).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/bootstrap.sh"
cd "$root"
# DDS stays on this host; a domain of its own unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 90) + 1 ))}"
exec "$root/.venv/bin/demo" "$@"
