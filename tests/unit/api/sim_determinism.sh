#!/usr/bin/env bash
# shiptwin-sim run as processes: the same scenario and seed give bit-identical CSVs, another
# seed another one; a bad scenario exits 2 naming the field. shiptwin-sim polar likewise.
set -u
sim=$1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
scenario() {
  printf '{"sea":{"sea_state":5,"encounter_angle_deg":45},"controller":{"mode":"off"},"duration_s":60,"output_interval_s":0.2,"seed":%s,"events":[{"t_s":20,"controller":{"mode":"vsc"}},{"t_s":40,"heading":{"setpoint_deg":10}}]}\n' "$1" > "$2"
}
scenario 7 "$tmp/a.json"; scenario 7 "$tmp/b.json"; scenario 8 "$tmp/c.json"
"$sim" run "$tmp/a.json" --csv "$tmp/a.csv" > "$tmp/a.out" || fail "run a"
"$sim" run "$tmp/b.json" --csv "$tmp/b.csv" > "$tmp/b.out" || fail "run b"
"$sim" run "$tmp/c.json" --csv "$tmp/c.csv" > "$tmp/c.out" || fail "run c"
[[ $(wc -l < "$tmp/a.csv") -eq 302 ]] || fail "expected 301 rows + header, got $(wc -l < "$tmp/a.csv") lines"
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "same seed, different CSV"
cmp -s "$tmp/a.csv" "$tmp/c.csv" && fail "different seeds, identical CSV"
grep -q fnv1a64 "$tmp/a.out" || fail "no final-state hash in the summary"
[[ $(grep final_state_hash "$tmp/a.out") == $(grep final_state_hash "$tmp/b.out") ]] || fail "hashes differ"
# A scenario without a seed runs with seed 0, deterministically.
echo '{"duration_s": 5}' > "$tmp/noseed.json"
"$sim" run "$tmp/noseed.json" --csv "$tmp/n1.csv" >/dev/null || fail "no-seed run"
"$sim" run "$tmp/noseed.json" --csv "$tmp/n2.csv" >/dev/null || fail "no-seed run 2"
cmp -s "$tmp/n1.csv" "$tmp/n2.csv" || fail "no-seed runs differ"
# Bad scenarios: exit 2, the field named on stderr.
echo '{"duration_s": 10, "sea": {"hs_m": 30, "t1_s": 5}}' > "$tmp/bad.json"
"$sim" run "$tmp/bad.json" > /dev/null 2> "$tmp/bad.err"; rc=$?
[[ $rc -eq 2 ]] || fail "bad scenario exit $rc, not 2"
grep -q '/sea/hs_m' "$tmp/bad.err" || fail "bad scenario message lacks /sea/hs_m: $(cat "$tmp/bad.err")"
echo '{"duration_s": 10, "events": [{"t_s": 1, "heading": {"setpoint_deg": "x"}}]}' > "$tmp/bad2.json"
"$sim" run "$tmp/bad2.json" > /dev/null 2> "$tmp/bad2.err"; rc=$?
[[ $rc -eq 2 ]] && grep -q '/events/0/heading/setpoint_deg' "$tmp/bad2.err" || fail "bad event not named (rc $rc)"
"$sim" run "$tmp/missing.json" > /dev/null 2>&1; [[ $? -eq 2 ]] || fail "missing file should exit 2"
"$sim" frobnicate > /dev/null 2>&1; [[ $? -eq 2 ]] || fail "unknown command should exit 2"
# shiptwin-sim polar: the scenario's `polar` request from its final state; the same numbers on 1
# and 3 threads; one CSV row per cell; a scenario without `polar`, or a bad one, exits 2.
printf '{"seed":3,"sea":{"sea_state":5,"encounter_angle_deg":90},"duration_s":20,"polar":{"headings_deg":[0,120,240],"speeds_mps":[4,8],"horizon_s":20,"seeds":2,"criteria":{"roll_rms_deg":3}}}\n' > "$tmp/p.json"
"$sim" polar "$tmp/p.json" --threads 1 > "$tmp/p1.json" 2> "$tmp/p1.err" || fail "polar: $(cat "$tmp/p1.err")"
"$sim" polar "$tmp/p.json" --threads 3 > "$tmp/p3.json" 2>/dev/null || fail "polar 3 threads"
cmp -s "$tmp/p1.json" "$tmp/p3.json" || fail "polar differs with the thread count"
grep -q '"recommended"' "$tmp/p1.json" || fail "polar JSON lacks recommended"
grep -q '"warmup_s": 20' "$tmp/p1.json" || fail "polar JSON lacks the warm-up"
grep -q 'simulated s per CPU s' "$tmp/p1.err" || fail "polar prints no timing"
"$sim" polar "$tmp/p.json" --csv > "$tmp/p.csv" 2>/dev/null || fail "polar csv"
[[ $(wc -l < "$tmp/p.csv") -eq 7 ]] || fail "polar CSV: expected 6 cells + header, got $(wc -l < "$tmp/p.csv")"
head -1 "$tmp/p.csv" | grep -q '^course_deg,speed_mps,encounter_angle_deg' || fail "polar CSV header"
"$sim" polar "$tmp/a.json" > /dev/null 2>&1; [[ $? -eq 2 ]] || fail "polar without a request should exit 2"
printf '{"duration_s":5,"polar":{"controller":"off","criteria":{"roll_rms_deg":4}}}\n' > "$tmp/pbad.json"
"$sim" polar "$tmp/pbad.json" > /dev/null 2> "$tmp/pbad.err"; rc=$?
[[ $rc -eq 2 ]] && grep -q '/polar/controller' "$tmp/pbad.err" || fail "bad polar not named (rc $rc)"
echo "deterministic: $(wc -l < "$tmp/a.csv") lines identical for seed 7, seed 8 differs; bad scenarios exit 2; polar the same on 1 and 3 threads"
