#!/usr/bin/env bash
# Create/refresh <repo>/.venv with python_bridge/requirements.txt.
# Idempotent: if .venv/.requirements.stamp holds the sha256 of requirements.txt (and the venv's
# python runs), nothing is done. Override the interpreter with PYTHON=/path/to/python3.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO_ROOT="$(cd "$SCRIPT_DIR/.." && pwd)"
REQ="$SCRIPT_DIR/requirements.txt"
VENV="$REPO_ROOT/.venv"
STAMP="$VENV/.requirements.stamp"
PY="${PYTHON:-python3}"

die() { echo "setup_venv.sh: error: $*" >&2; exit 1; }

[ -f "$REQ" ] || die "requirements file not found: $REQ"
command -v sha256sum >/dev/null 2>&1 || die "sha256sum not found (coreutils)"
WANT="$(sha256sum "$REQ" | cut -d' ' -f1)"

if [ -f "$STAMP" ] && [ "$(cat "$STAMP" 2>/dev/null)" = "$WANT" ] && [ -x "$VENV/bin/python" ] \
   && "$VENV/bin/python" -c "" >/dev/null 2>&1; then
    echo "setup_venv.sh: $VENV is up to date"
    exit 0
fi

command -v "$PY" >/dev/null 2>&1 || die "'$PY' not found on PATH (set PYTHON=/path/to/python3)"
"$PY" -c 'import sys; assert sys.version_info >= (3, 8)' 2>/dev/null \
    || die "'$PY' is not Python >= 3.8 ($("$PY" --version 2>&1 || true))"

if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "" >/dev/null 2>&1; then
    echo "setup_venv.sh: creating $VENV with $("$PY" --version 2>&1)"
    rm -rf "$VENV"
    "$PY" -m venv "$VENV" \
        || die "'$PY -m venv $VENV' failed (on Debian install python3-venv)"
fi

rm -f "$STAMP"
echo "setup_venv.sh: installing $REQ"
"$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$REQ" \
    || die "pip install -r $REQ failed (see pip output above)"
"$VENV/bin/python" -c "import libsumo, sumolib, zenoh" \
    || die "installed packages do not import (libsumo/sumolib/zenoh)"
[ -x "$VENV/bin/netconvert" ] || die "netconvert missing in $VENV/bin (eclipse-sumo install broken?)"

echo "$WANT" > "$STAMP"
echo "setup_venv.sh: $VENV ready"
