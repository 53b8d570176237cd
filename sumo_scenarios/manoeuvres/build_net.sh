#!/usr/bin/env bash
# Regenerate freeway.net.xml from the .nod.xml/.edg.xml sources with the venv's netconvert.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
NETCONVERT="${NETCONVERT:-$REPO/.venv/bin/netconvert}"
[ -x "$NETCONVERT" ] || { echo "build_net.sh: $NETCONVERT not found; run python_bridge/setup_venv.sh" >&2; exit 1; }
cd "$HERE"
"$NETCONVERT" --node-files freeway.nod.xml --edge-files freeway.edg.xml \
    --no-turnarounds true --offset.disable-normalization true \
    --output-file freeway.net.xml
