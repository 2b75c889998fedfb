#!/usr/bin/env bash
# Issue 17 acceptance (crash safety): modslamd saving its map every 2 s while a synthetic RGB-D sequence
# plays at 30 Hz is killed with SIGKILL at ITERATIONS random moments. After every kill the map file must be
# there (once the first save happened) and complete: SQLite's integrity_check says ok and modslam_map loads
# it. Odd kills come at a random moment of a run that started from the file the previous one left (--map),
# so the daemon also relocalises in it and continues it; even ones are aimed at an autosave (0-30 ms after
# it should start) of a run mapping afresh. Prints how many kills left an unfinished FILE.tmp (killed during
# a save, the previous file intact).
# Usage: map_crash_safety_test.sh BIN_DIR SOURCE_DIR WORK_DIR [ITERATIONS]
set -euo pipefail
bin=$1 src=$2 work=$3 iterations=${4:-20}
frames=600
domain=$((60 + (RANDOM + $$) % 20))  # 60-79: no other test uses these
rm -rf "$work" && mkdir -p "$work"
sequence=$work/../test_sequences/crash_loop_${frames}_rgbd
if [ ! -d "$sequence" ]; then
  "$bin/modslam_synth" --out "$sequence.tmp$$" --frames $frames --trajectory loop >/dev/null
  mv "$sequence.tmp$$" "$sequence" 2>/dev/null || rm -rf "$sequence.tmp$$"
fi
config=$src/bringup/config/synthetic_rgbd.yaml
map=$work/map.db
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; tail -30 "$work"/daemon_*.log | tail -60; exit 1; }

integrity() {
  python3 - "$1" <<'PY'
import sqlite3, sys
db = sqlite3.connect(f"file:{sys.argv[1]}?mode=ro", uri=True)
print(db.execute("PRAGMA integrity_check").fetchone()[0])
PY
}

# Waits for the daemon's first "saved" log line after the first second, then until 0-30 ms after the next
# autosave should start (2 s after that line); at most 12 s.
aim_at_save() {
  python3 - "$1" <<'PY'
import datetime, random, re, sys, time
log, start = sys.argv[1], time.time()
pattern = re.compile(r"^\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3})\] \[daemon\] \[info\] saved ")
while time.time() - start < 12:
    for line in open(log, errors="replace"):
        m = pattern.match(line)
        if not m:
            continue
        saved = datetime.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S.%f").timestamp()
        if saved < start + 1:
            continue
        time.sleep(max(0.0, saved + 2.0 + random.uniform(0.0, 0.03) - time.time()))
        sys.exit(0)
    time.sleep(0.05)
PY
}

torn=0 saved_kills=0
for i in $(seq 1 "$iterations"); do
  map_option=()
  # Random kills continue the file; aimed ones map afresh (a map that grows is saved every 2 s, one the
  # camera only relocalises in is not saved again), replacing the file from their first save on.
  [ -f "$map" ] && [ $((i % 2)) -eq 1 ] && map_option=(--map "$map")
  "$bin/modslamd" --config "$config" --domain $domain --save-map "$map" --autosave-s 2 "${map_option[@]}" \
    --log-level info >"$work/daemon_$i.log" 2>&1 &
  daemon=$!; pids+=($daemon)
  "$bin/modslam_play" --domain $domain --dataset "$sequence" --rate 1.0 >"$work/play_$i.log" 2>&1 &
  player=$!; pids+=($player)
  if [ $((i % 2)) -eq 1 ]; then
    # 1 to 9 s in: before, between or (rarely: a save takes some tens of ms of every 2 s) during a save.
    sleep "$(python3 -c "import random; print(round(random.uniform(1.0, 9.0), 3))")"
  else
    # Aimed at a save: the next one starts 2 s after the last logged one ended; kill 0-30 ms into it.
    aim_at_save "$work/daemon_$i.log"
  fi
  kill -9 $daemon; wait $daemon 2>/dev/null || true
  kill -9 $player 2>/dev/null || true; wait $player 2>/dev/null || true
  [ -f "$map.tmp" ] && torn=$((torn + 1))
  if [ ! -f "$map" ]; then
    grep -q "saved $map" "$work/daemon_$i.log" && fail "kill $i: the log says the map was saved, but $map is missing"
    echo "kill $i: no save yet"
    continue
  fi
  saved_kills=$((saved_kills + 1))
  result=$(integrity "$map")
  [ "$result" = "ok" ] || fail "kill $i: integrity_check says '$result'"
  "$bin/modslam_map" "$map" >"$work/map_$i.txt" 2>&1 || fail "kill $i: modslam_map refuses the file: $(cat "$work/map_$i.txt")"
  echo "kill $i: $(sed -n 4p "$work/map_$i.txt")"
done
echo "$iterations kills: the map file was complete after all $saved_kills that followed a save; $torn left an unfinished map.db.tmp (killed during a save)"
[ "$saved_kills" -gt 0 ] || fail "no save happened in $iterations runs"
