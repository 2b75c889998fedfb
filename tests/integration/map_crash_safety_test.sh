#!/usr/bin/env bash
# Issue 17 acceptance (crash safety): modslamd saving its map every 2 s while a synthetic RGB-D sequence
# plays at 30 Hz is killed with SIGKILL at ITERATIONS random moments. After every kill the map file must be
# there (once the first save happened) and complete: SQLite's integrity_check says ok and modslam_map loads
# it. Each run after the first starts from the file the previous one left (--map), so the daemon also
# relocalises in it and continues it. Prints how many kills left an unfinished FILE.tmp (killed during a save).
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

torn=0 saved_kills=0
for i in $(seq 1 "$iterations"); do
  map_option=()
  [ -f "$map" ] && map_option=(--map "$map")
  "$bin/modslamd" --config "$config" --domain $domain --save-map "$map" --autosave-s 2 "${map_option[@]}" \
    --log-level info >"$work/daemon_$i.log" 2>&1 &
  daemon=$!; pids+=($daemon)
  "$bin/modslam_play" --domain $domain --dataset "$sequence" --rate 1.0 >"$work/play_$i.log" 2>&1 &
  player=$!; pids+=($player)
  # 1 to 9 s in: before, between and during saves (each takes some tens of ms).
  sleep "$(python3 -c "import random; print(round(random.uniform(1.0, 9.0), 3))")"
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
