#!/usr/bin/env bash
# Writes the trace references that tests/it/byte_identity.rs and envelope_scenarios.rs check,
# from the binary BIN (two runs at a time):
#   bash tests/it/references/make.sh BIN > tests/it/references/traces.txt
# One line per run: the SHA-256 of its trace.csv (of a fleet's trace.csv files one after the
# other, in path order; "none" when it wrote none), its exit code, and the run:
# - `sim` (pure model, local) and `run` (SUMO, Zenoh in process) of every scenario under its own
#   laws and under each of its [comparison.laws];
# - `sim --transport zenoh` under its own laws, except where that run takes minutes: the
#   64-platoon fleet freeway_many (tests/it/fleet.rs checks its platoons against their lone runs)
#   and the two HWFET drive cycles, 723 s and 120 s long (their pure and SUMO runs are here).
set -euo pipefail
B=$(realpath "$1")
cd "$(dirname "$0")/../../.."
one() { # mode scenario law [flags...]
  local mode=$1 sc=$2 law=$3; shift 3
  local d; d=$(mktemp -d); rm -rf "$d"
  local extra=(); [ "$law" != - ] && extra=(--law "$law")
  local code=0
  "$B" "$mode" "$sc" "${extra[@]}" "$@" --out "$d" --no-plots --no-check --quiet >/dev/null 2>&1 || code=$?
  local h=none
  if [ -d "$d" ] && [ -n "$(find "$d" -name trace.csv)" ]; then
    h=$(find "$d" -name trace.csv | LC_ALL=C sort | xargs cat | sha256sum | cut -c1-64)
  fi
  echo "$h $code $mode $sc $law $*" | sed 's/ $//'
  rm -rf "$d"
}
export -f one; export B
runs() {
  for sc in $(find sumo_scenarios -name '*.toml' ! -name '*.envelope.toml' | LC_ALL=C sort); do
    laws=$(python3 -c "import tomllib,sys; d=tomllib.load(open(sys.argv[1],'rb')); print(' '.join(sorted(d.get('comparison',{}).get('laws',{}))))" "$sc")
    for law in - $laws; do echo "sim $sc $law"; echo "run $sc $law"; done
    case $sc in */freeway_many.toml | */hwfet.toml | */hwfet_050ms.toml) continue ;; esac
    echo "sim $sc - --transport zenoh"
  done
}
echo "# made by bash tests/it/references/make.sh with the binary of commit ${REF_COMMIT:-unknown}"
runs | xargs -P 2 -L 1 bash -c 'one "$@"' _ | LC_ALL=C sort -k3
