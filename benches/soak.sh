#!/usr/bin/env bash
# Soak: the paper platoon over Zenoh in three processes (a bridge and two `control`) on loopback
# TCP with the run's logins, for SOAK_S seconds of simulated time (default 3600), --trace-every 1000;
# an observer churning all along (connect, subscribe to platoon/<p>/**, 300 steps, disconnect);
# follower 3's controller crashing half-way (1800 s) and restarting 10 s later (a [[faults]]
# window). eps is judged on [12 s, the crash], delta over the whole run. Prints the steps held,
# the bridge's RSS at 5 s and 30 min of wall time and at the end, late commands, rejected messages, what the
# observer missed, and the bridge's exit code with its reason. Everything it wrote stays in
# SOAK_DIR (default runs/soak). Needs `make venv` and `cargo build --release`.
#   bash benches/soak.sh            # SOAK_S=600 bash benches/soak.sh for a shorter one
set -euo pipefail
cd "$(dirname "$0")/.."
soak_s=${SOAK_S:-3600}
bin=target/release/platoon
py=.venv/bin/python
crash_s=$((soak_s / 2))
dir=${SOAK_DIR:-runs/soak}
rm -rf "$dir" && mkdir -p "$dir"
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
s=$dir/soak.toml
sed -e 's/^name = .*/name = "soak"/' -e "s/^duration_s = .*/duration_s = $soak_s.0/" \
    -e "s/^settle_window_s = .*/settle_window_s = [12.0, $crash_s.0]/" \
    -e "s/^windows_s = .*/windows_s = [[0.0, $soak_s.0], [$crash_s.0, $soak_s.0]]/" \
    sumo_scenarios/paper_straight/eps_0_1.toml > "$s"
cat >> "$s" <<EOF

[[faults]]
follower = 3
crash_s = $crash_s.0
restart_s = $((crash_s + 10)).0
fallback = "hold_force"
EOF
cred=$dir/credentials.json
"$bin" sim "$s" --out "$dir/out" --external-controllers --listen tcp/127.0.0.1:0 \
    --credentials "$cred" --trace-every 1000 --no-plots --quiet --no-check \
    --startup-timeout-s 60 2> "$dir/bridge.err" > "$dir/bridge.out" &
bridge=$!
for _ in $(seq 600); do grep -q "listening on" "$dir/bridge.err" && break; sleep 0.1; done
ep=$(grep -o "tcp/127.0.0.1:[0-9]*" "$dir/bridge.err" | head -1)
"$bin" control "$s" --connect "$ep" --credentials "$cred" --vehicles 1,2,3,4 > "$dir/c1.out" 2>&1 &
"$bin" control "$s" --connect "$ep" --credentials "$cred" --vehicles 5,6,7,8 > "$dir/c2.out" 2>&1 &
rss() { awk '/VmRSS/ {print $2}' "/proc/$bridge/status" 2>/dev/null || echo 0; }
# The first RSS once stepping: 5 s in.
sleep 5
rss_start=$(rss)
"$py" tests/it/zenoh_support/observer.py --platoon soak --connect "$ep" --credentials "$cred" \
    --churn-steps 300 --timeout-s 100000 > "$dir/observer.out" 2> "$dir/observer.err" &
rss_peak=$rss_start
rss_last=$rss_start
rss_half=
: > "$dir/rss.log"
t=0
while kill -0 "$bridge" 2>/dev/null; do
  r=$(rss); [ "$r" -gt 0 ] && rss_last=$r && [ "$r" -gt "$rss_peak" ] && rss_peak=$r
  [ "$t" -eq 1800 ] && rss_half=$r
  [ $((t % 30)) -eq 0 ] && [ "$r" -gt 0 ] && echo "$t $r" >> "$dir/rss.log"
  sleep 1; t=$((t + 1))
done
wait "$bridge" && status=0 || status=$?
wait || true
summary=$dir/out/summary.json
echo "soak: ${soak_s} s simulated; bridge exit $status; everything is in $dir"
"$py" - "$summary" "$rss_start" "$rss_last" "$rss_peak" "$dir/observer.out" "$dir/rss.log" "${rss_half:-?}" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"soak: ok {s['ok']}, failure {s['failure']}")
for w in s["overall"].get("windows", []):
    print(f"soak: window [{w['from_s']}, {w['to_s']}] s: max|e| {w['max_abs_error_m']} m")
steps = s.get("steps_run", s.get("steps"))
print(f"soak: steps held {s['steps_recorded'] if 'steps_recorded' in s else steps} of {s.get('steps_planned')}")
print(f"soak: bridge RSS {sys.argv[2]} kB at 5 s, {sys.argv[7]} kB at 30 min, {sys.argv[3]} kB at the end, peak {sys.argv[4]} kB")
print(f"soak: late commands {s['late_commands']}, rejected messages {s['rejected_messages']}, collisions {len(s['collisions'])}")
series = [line.split() for line in open(sys.argv[6])]
print("soak: bridge RSS every 30 s of wall time (s: kB): " + ", ".join(f"{t}: {r}" for t, r in series))
print(f"soak: delta held {s['delta_held']}, eps held on the settle window {s['eps_held_on_settle_window']}")
print("soak: observer " + open(sys.argv[5]).read().strip().splitlines()[-1])
EOF
for f in bridge.err c1.out c2.out; do echo "soak: $f: $(tail -n 2 "$dir/$f" | tr '\n' ' ')"; done
