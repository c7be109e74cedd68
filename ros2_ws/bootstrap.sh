#!/usr/bin/env bash
# Build the whole workspace from PyPI wheels: .venv/ at the repo root with ROS 2 Jazzy,
# the project's pip packages, then `colcon build` of ros2_ws/src into ros2_ws/install.
#
# Usage: ros2_ws/bootstrap.sh          install exactly what constraints-py3XX.txt pins
#        ros2_ws/bootstrap.sh --lock   resolve requirements.txt afresh and rewrite that lock
# Env:   PYTHON=python3.12 picks the interpreter for a new venv (default python3).
# Idempotent: an existing venv is reused and pip/colcon only redo what changed.
set -euo pipefail

WS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$WS")"
VENV="$ROOT/.venv"
MODE="${1:-install}"

log() { printf '[bootstrap %(%H:%M:%S)T] %s\n' -1 "$*"; }

if [[ "$MODE" == "--lock" ]]; then
    rm -rf "$VENV"   # a lock is taken from a fresh venv only, so nothing stale gets pinned
fi
if [[ ! -x "$VENV/bin/python" ]]; then
    log "creating $VENV with $(command -v "${PYTHON:-python3}")"
    "${PYTHON:-python3}" -m venv "$VENV"
fi
PY="$VENV/bin/python"
PYVER="$("$PY" -c 'import sys; print(f"{sys.version_info[0]}{sys.version_info[1]}")')"
case "$PYVER" in
    310|311|312|313) ;;
    *) echo "bootstrap: Python 3.10-3.13 needed (the ROS wheels exist for those), got $PYVER" >&2
       exit 1 ;;
esac
LOCK="$WS/constraints-py$PYVER.txt"

pip_install() { "$PY" -m pip install --disable-pip-version-check --no-input "$@"; }

if [[ "$MODE" == "--lock" ]]; then
    log "resolving requirements.txt afresh (no pins) for Python $PYVER"
    PINS=()
elif [[ -f "$LOCK" ]]; then
    log "installing the pinned set from $(basename "$LOCK")"
    PINS=(-c "$LOCK")
else
    echo "bootstrap: no lock $LOCK for this Python; run 'ros2_ws/bootstrap.sh --lock'" >&2
    exit 1
fi
# pip and setuptools first, so the editable install below builds with the pinned ones.
pip_install -q "${PINS[@]}" --upgrade pip setuptools wheel
pip_install -q "${PINS[@]}" -r "$WS/requirements.txt"
# The project's own pip package with its test and bench extras (pytest, hypothesis,
# casadi), editable: code changes need no re-install. Compat mode
# puts homotopy_core/ itself on sys.path (a .pth): with setuptools' default import hook,
# the folder homotopy_core/ at the repo root would shadow the package as a namespace
# package whenever the cwd is the repo root (python -m pytest, python -c ...). Chosen, so
# setuptools' 20-line notice that compat mode is transitional is filtered out of the log.
PYTHONWARNINGS="ignore:Compat editable installs" \
    pip_install -q "${PINS[@]}" --no-build-isolation --config-settings editable_mode=compat \
    -e "$ROOT/homotopy_core[test,bench]"
if [[ "$MODE" == "--lock" ]]; then
    "$PY" "$WS/lock.py" freeze "$LOCK"
    log "wrote $LOCK"
fi
# Everything installed must match the lock exactly (catches a stale or partial lock).
"$PY" "$WS/lock.py" check "$LOCK"

log "pointing the wheels' CMake exports at this Python's include dirs"
"$PY" "$WS/fix_cmake_exports.py" "$VENV"

log "colcon build"
# The venv root is the ROS install prefix (share/, lib/) that colcon builds against.
# shellcheck disable=SC1091
source "$VENV/bin/activate"
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
cd "$WS"
# colcon's ament prefix-path extension reads AMENT_PREFIX_PATH to chain colcon workspaces; the venv
# is the wheels' prefix, not a colcon workspace (no local_setup.*), so the extension would only warn
# and skip it: it has nothing to add here and is left out (COLCON_EXTENSION_BLOCKLIST, this call only).
# CMake still gets AMENT_PREFIX_PATH for the ament index.
COLCON_EXTENSION_BLOCKLIST=colcon_core.prefix_path.ament colcon --log-base "$WS/log" build \
    --base-paths "$WS/src" --build-base "$WS/build" --install-base "$WS/install" \
    --symlink-install --event-handlers summary+ \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$PY"
log "done: source ros2_ws/activate"
