#!/usr/bin/env bash
# Idempotent set-up: the project virtual environment in .venv with every pinned
# dependency and sas_ros itself (editable). Fast when nothing changed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    echo "[bootstrap] creating $venv"
    "$python" -m venv "$venv"
fi

stamp="$venv/.sas_ros-installed"
want="$(cat "$root/requirements.txt" "$root/setup.py" "$root/setup.cfg" | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && (cd / && "$venv/bin/python" -c "import sas_ros" 2>/dev/null); then
    exit 0
fi

echo "[bootstrap] installing pinned dependencies (first run takes a few minutes)"
log="$venv/bootstrap.log"
if ! { "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.txt" &&
       "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
           -e "$root"; } > "$log" 2>&1; then
    cat "$log" >&2
    echo "[bootstrap] installation failed (log: $log)" >&2
    exit 1
fi
echo "$want" > "$stamp"
echo "[bootstrap] ready: $venv"
