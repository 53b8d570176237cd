#!/usr/bin/env bash
# Create/refresh <repo>/.venv: the exact pins of python_bridge/requirements.txt, then python_bridge
# itself as an editable install (pip install -e python_bridge), so the venv imports the same source
# tree the Rust binary runs.
# Idempotent: if .venv/.requirements.stamp holds the sha256 of requirements.txt and pyproject.toml,
# the venv's python runs and it resolves platoon_bridge to this tree, nothing is done.
# Override the interpreter with PYTHON=/path/to/python3 (>= 3.11).
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO_ROOT="$(cd "$SCRIPT_DIR/.." && pwd)"
REQ="$SCRIPT_DIR/requirements.txt"
PYPROJECT="$SCRIPT_DIR/pyproject.toml"
VENV="$REPO_ROOT/.venv"
STAMP="$VENV/.requirements.stamp"
PY="${PYTHON:-python3}"
PIP=(-m pip --disable-pip-version-check -q)
# Where the venv must find the package: the source tree, not a copy.
WANT_INIT="$SCRIPT_DIR/platoon_bridge/__init__.py"

die() { echo "setup_venv.sh: error: $*" >&2; exit 1; }

[ -f "$REQ" ] || die "requirements file not found: $REQ"
[ -f "$PYPROJECT" ] || die "package metadata not found: $PYPROJECT"
command -v sha256sum >/dev/null 2>&1 || die "sha256sum not found (coreutils)"
WANT="$(cd "$SCRIPT_DIR" && sha256sum requirements.txt pyproject.toml | sha256sum | cut -d' ' -f1)"

venv_python_ok() {
    [ -x "$VENV/bin/python" ] \
        && "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1
}

# Where the venv's python finds platoon_bridge, from outside the source tree (nothing is imported).
package_origin() {
    (cd / && "$VENV/bin/python" -c \
        'import importlib.util as u; s = u.find_spec("platoon_bridge"); print(s.origin if s else "")' \
        2>/dev/null) || true
}

if [ -f "$STAMP" ] && [ "$(cat "$STAMP" 2>/dev/null)" = "$WANT" ] && venv_python_ok \
   && [ "$(package_origin)" = "$WANT_INIT" ]; then
    echo "setup_venv.sh: $VENV is up to date"
    exit 0
fi

command -v "$PY" >/dev/null 2>&1 || die "'$PY' not found on PATH (set PYTHON=/path/to/python3)"
"$PY" -c 'import sys; assert sys.version_info >= (3, 11)' 2>/dev/null \
    || die "'$PY' is not Python >= 3.11 ($("$PY" --version 2>&1 || true)); set PYTHON=/path/to/python3.11"

if ! venv_python_ok; then
    echo "setup_venv.sh: creating $VENV with $("$PY" --version 2>&1)"
    rm -rf "$VENV"
    "$PY" -m venv "$VENV" \
        || die "'$PY -m venv $VENV' failed (on Debian install python3-venv)"
fi

rm -f "$STAMP"
echo "setup_venv.sh: installing $REQ"
"$VENV/bin/python" "${PIP[@]}" install -r "$REQ" \
    || die "pip install -r $REQ failed (see pip output above)"
# The pinned setuptools from requirements.txt builds it (no isolated build env, no unpinned download);
# the dependencies are already there, and pip check below proves they satisfy pyproject.toml.
echo "setup_venv.sh: installing $SCRIPT_DIR (editable)"
"$VENV/bin/python" "${PIP[@]}" install --no-build-isolation --no-deps -e "$SCRIPT_DIR" \
    || die "pip install -e $SCRIPT_DIR failed (see pip output above)"
"$VENV/bin/python" -m pip check >/dev/null \
    || die "installed packages are inconsistent: $("$VENV/bin/python" -m pip check 2>&1 | tr '\n' ' ')
(pyproject.toml's dependencies must equal the pins in requirements.txt)"

got="$(package_origin)"
[ "$got" = "$WANT_INIT" ] \
    || die "the venv's python resolves platoon_bridge to '${got:-nothing}', expected $WANT_INIT"
(cd / && "$VENV/bin/python" -c "import platoon_bridge, platoon_bridge.cc, libsumo, sumolib, zenoh") \
    || die "installed packages do not import outside the source tree (platoon_bridge/libsumo/sumolib/zenoh)"
"$VENV/bin/python" -m mypy --version >/dev/null || die "mypy does not run in $VENV"
[ -x "$VENV/bin/netconvert" ] || die "netconvert missing in $VENV/bin (eclipse-sumo install broken?)"

echo "$WANT" > "$STAMP"
echo "setup_venv.sh: $VENV ready"
