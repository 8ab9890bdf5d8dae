#!/usr/bin/env bash
# The whole default test suite: set up (idempotent), then pytest. With arguments: pytest with just those.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/bootstrap.sh"
cd "$root"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if [ "$#" -gt 0 ]; then
    exec "$root/.venv/bin/python" -m pytest "$@"
fi
# Both cores: every test but the wall-clock-window ones on two workers, then those alone (a busy
# second core would stretch their windows).
status=0
"$root/.venv/bin/python" -m pytest -n 2 --dist worksteal -m "not timing" || status=$?
"$root/.venv/bin/python" -m pytest -m timing || { code=$?; [ "$status" -ne 0 ] || status=$code; }
exit "$status"
