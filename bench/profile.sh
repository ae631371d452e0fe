#!/bin/bash
# Profiles behind docs/performance.md ("Profiles"): instruction counts with callgrind (stable on a
# loaded machine), allocations with heaptrack, and where the time goes with perf's cpu-clock
# sampling. Each writes its raw file and a text summary into OUT (default build/bench/profiles).
#   bench/profile.sh BUILD_DIR [OUT] [WHAT...]
#     WHAT: tick (callgrind, one twin's control tick), rest (callgrind, server: 3000 GET + 3000 PUT
#           heading, 100 twins), restore (callgrind, restoring 2000 twins from --state-dir),
#           heap (heaptrack, 500 twins for 20 s), perf (perf cpu-clock, 5000 twins for 10 s)
#     default: all of them (about 10 minutes on 2 cores).
# Loopback only; every server started here is stopped by its pid; every wait is bounded.
set -uo pipefail
BUILD=${1:?usage: bench/profile.sh BUILD_DIR [OUT] [WHAT...]}
OUT=${2:-build/bench/profiles}
shift $(($# >= 2 ? 2 : 1))
WHAT=${*:-tick rest restore heap perf}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
find_bin() {  # the shallowest match (BUILD/bench/core_bench before a nested build's)
  find "$BUILD" -type f -name "$1" -perm -u+x | awk '{ print length($0), $0 }' | sort -n |
    head -1 | cut -d' ' -f2-
}
SRV=$(find_bin shiptwin-server)
LG=$(find_bin shiptwin-loadgen)
BENCH=$(find_bin core_bench)
ulimit -n "$(ulimit -Hn)"

# Ir per call of a function in a callgrind file: python reads the calls= lines.
per_call() {
  /usr/bin/python3 - "$1" "$2" <<'PY'
import re, sys
txt = open(sys.argv[1]).read(); fn = sys.argv[2]
names = {m.group(1): m.group(2) for m in re.finditer(r'^c?fn=\((\d+)\) (.*)$', txt, re.M)}
ids = {k for k, v in names.items() if v == fn}
lines = txt.splitlines(); calls = 0
for i, l in enumerate(lines):
    m = re.match(r'cfn=\((\d+)\)', l)
    if m and m.group(1) in ids and i + 1 < len(lines) and lines[i + 1].startswith('calls='):
        calls += int(lines[i + 1].split('=')[1].split()[0])
total = int(re.search(r'^(?:totals|summary): (\d+)', txt, re.M).group(1))
print(f"{fn}: {calls} calls, {total} Ir collected, {total / max(calls, 1):.0f} Ir per call")
PY
}

# start_server LOG ARGS...: sets PID and PORT (the server prints its port on stdout).
start_server() {
  local log=$1
  shift
  "$@" >"$log.out" 2>"$log.err" &
  PID=$!
  PORT=
  for _ in $(seq 1 600); do
    PORT=$(grep -o 'listening http://[^ ]*' "$log.out" 2>/dev/null | sed 's/.*://')
    [[ -n $PORT ]] && break
    sleep 0.1
  done
  [[ -n $PORT ]] || { echo "server did not start: $(tail -2 "$log.err")"; kill "$PID" 2>/dev/null; return 1; }
}
# SIGTERM to the server; under a wrapper script (heaptrack) to the wrapper's child processes too.
stop_server() {
  local c
  for c in $(pgrep -P "$PID" -x shiptwin-server); do kill -TERM "$c" 2>/dev/null; done
  kill -TERM "$PID" 2>/dev/null
  timeout 120 tail --pid="$PID" -f /dev/null
}

for w in $WHAT; do
  case $w in
  tick)
    echo "== tick: callgrind of Twin::Step (RK4, one twin)"
    valgrind --tool=callgrind --toggle-collect='shiptwin::core::Twin::Step()' \
      --callgrind-out-file="$OUT/tick.callgrind" "$BENCH" --benchmark_filter='BM_TwinTickRk4$' \
      --benchmark_min_time=0.05 >/dev/null 2>&1
    per_call "$OUT/tick.callgrind" 'shiptwin::core::Twin::Step()' | tee "$OUT/tick.txt"
    callgrind_annotate "$OUT/tick.callgrind" 2>/dev/null | grep -E '^ *[0-9,]+ \(' | head -16 |
      cut -c1-160 | tee -a "$OUT/tick.txt"
    ;;
  rest)
    echo "== rest: callgrind of the server, 100 twins, 3000 GET + 3000 PUT heading (hey -c 1)"
    start_server "$OUT/rest" valgrind --tool=callgrind --callgrind-out-file="$OUT/rest.callgrind" \
      "$SRV" --host 127.0.0.1 --port 0 --no-demo --log-level warn || continue
    "$LG" create --port "$PORT" --count 100 --conns 1 >/dev/null
    hey -n 3000 -c 1 "http://127.0.0.1:$PORT/api/v1/twins/b-17" >/dev/null
    hey -n 3000 -c 1 -m PUT -T application/json -d '{"setpoint_deg": 10}' \
      "http://127.0.0.1:$PORT/api/v1/twins/b-18/heading" >/dev/null
    curl -s "http://127.0.0.1:$PORT/metrics" | grep -E '^shiptwin_(ticks_total|telemetry_frames_total|http_requests_total)' >"$OUT/rest.counts"
    stop_server
    {
      cat "$OUT/rest.counts"
      per_call "$OUT/rest.callgrind" 'shiptwin::server::Router::Handle(shiptwin::server::HttpRequest const&) const'
      callgrind_annotate --inclusive=yes "$OUT/rest.callgrind" 2>/dev/null |
        grep -E 'Router::Handle|TwinView|TwinViewJson|BuildConfigJson|Shard::StepTwin|Twin::Step\(\)|PublishTelemetry' |
        cut -c1-160
    } | tee "$OUT/rest.txt"
    ;;
  restore)
    echo "== restore: callgrind of Snapshotter::RestoreAll, 2000 twins"
    state=$(mktemp -d)
    start_server "$OUT/restore-a" "$SRV" --host 127.0.0.1 --port 0 --no-demo --max-twins 2010 \
      --state-dir "$state" --snapshot-interval-s 3600 --log-level warn || continue
    "$LG" create --port "$PORT" --count 2000 --conns 8 >/dev/null
    sleep 2
    stop_server
    start_server "$OUT/restore-b" valgrind --tool=callgrind \
      --toggle-collect='shiptwin::server::Snapshotter::RestoreAll()' \
      --callgrind-out-file="$OUT/restore.callgrind" "$SRV" --host 127.0.0.1 --port 0 --no-demo \
      --max-twins 2010 --state-dir "$state" --snapshot-interval-s 3600 --log-level info || continue
    for _ in $(seq 1 2400); do grep -q 'restored twins' "$OUT/restore-b.err" && break; sleep 0.25; done
    stop_server
    rm -rf "$state"
    {
      grep -o 'restored twins.*' "$OUT/restore-b.err"
      callgrind_annotate --inclusive=yes "$OUT/restore.callgrind" 2>/dev/null |
        grep -E '^ *[0-9,]+ \(' | sed -n 5,30p | cut -c1-160
    } | tee "$OUT/restore.txt"
    ;;
  heap)
    # Two runs, 2 s and 22 s after creating 500 twins: the difference in allocation calls is what
    # 20 s of steady running allocates (creation allocates the same in both).
    echo "== heap: heaptrack of the server, 500 twins, 2 s and 22 s of running"
    # A third run has one 10 Hz per-twin stream per twin for the 20 s: allocations per frame sent.
    for secs in 2 22 subs; do
      rm -f "$OUT/heap-$secs".*zst "$OUT/heap-$secs.zst"
      start_server "$OUT/heap-$secs" heaptrack -o "$OUT/heap-$secs" "$SRV" --host 127.0.0.1 \
        --port 0 --no-demo --max-connections 1000 --log-level warn || continue 2
      "$LG" create --port "$PORT" --count 500 --conns 4 >/dev/null
      if [[ $secs == subs ]]; then
        "$LG" stream --port "$PORT" --count 500 --mode twin --hz 10 --warmup-s 0 --seconds 20 \
          --linger-s 1 >"$OUT/heap-subs.stream.json" 2>/dev/null
      else
        sleep "$secs"
      fi
      curl -s "http://127.0.0.1:$PORT/metrics" | grep -E '^shiptwin_(ticks_total|telemetry_frames_total|stream_frames_sent_total) ' >"$OUT/heap-$secs.counts"
      stop_server
      heaptrack_print -f "$OUT/heap-$secs.zst" --print-allocators 2>/dev/null >"$OUT/heap-$secs.txt"
    done
    /usr/bin/python3 - "$OUT" <<'PY' | tee "$OUT/heap.txt"
import re, sys
out = sys.argv[1]
def read(secs):
    t = open(f"{out}/heap-{secs}.txt").read()
    m = (re.search(r"calls to allocation functions: (\d+)", t) or
         re.search(r"^\s*allocations:\s*(\d+)", t, re.M))
    calls = int(m.group(1))
    c = dict(l.split() for l in open(f"{out}/heap-{secs}.counts"))
    return calls, float(c["shiptwin_ticks_total"]), float(c["shiptwin_telemetry_frames_total"])
def sent(secs):
    c = dict(l.split() for l in open(f"{out}/heap-{secs}.counts"))
    return float(c.get("shiptwin_stream_frames_sent_total", 0))
a, b, s = read(2), read(22), read("subs")
d = [b[i] - a[i] for i in range(3)]
print(f"20 s of running, no subscribers: {d[0]:+.0f} allocation calls (run-to-run noise of the "
      f"500 creations is a few hundred) for {d[1]:.0f} ticks and {d[2]:.0f} telemetry frames: "
      f"|per tick| < {max(abs(d[0]), 500) / d[1]:.4f}")
frames = sent("subs") - sent(22)
print(f"20 s with one 10 Hz stream per twin: {s[0] - a[0]:+.0f} allocation calls for {frames:.0f} "
      f"frames sent (500 connections set up included): {(s[0] - a[0]) / max(frames, 1):.2f} per frame")
PY
    grep -B1 -A3 "HistoryRing::Push" "$OUT/heap-22.txt" | head -6
    ;;
  perf)
    echo "== perf: cpu-clock samples of the server, 5000 twins, 10 s"
    start_server "$OUT/perf" "$SRV" --host 127.0.0.1 --port 0 --no-demo --max-twins 5010 \
      --log-level warn || continue
    "$LG" create --port "$PORT" --count 5000 --conns 8 >/dev/null
    sleep 3
    perf record -e cpu-clock -F 2000 -p "$PID" -o "$OUT/perf.data" -- sleep 10 >/dev/null 2>&1
    stop_server
    perf report -i "$OUT/perf.data" --stdio --no-children --sort symbol 2>/dev/null |
      grep -E '^ +[0-9.]+%' | head -25 | cut -c1-150 | tee "$OUT/perf.txt"
    ;;
  *) echo "unknown: $w" ;;
  esac
done
