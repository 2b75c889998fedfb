#!/usr/bin/env bash
# Issue 4 acceptance, as separate processes on one host: modslamd, modslam_play and modslam_record on a fresh
# DDS domain. Plays 300 synthetic RGB-D frames at 30 Hz in two parts (the player restarts after frame 200,
# as a camera driver would), with a second recorder joining between the parts. Checks:
#   - every frame's pose reaches the recorder, and the daemon shuts down cleanly on SIGINT (exit 0);
#   - the trajectory's ATE is within 10% of modslam_run's on the same frames;
#   - the late recorder receives keyframes and map points published before it joined;
#   - no shared-memory files of these processes are left in /dev/shm.
# Usage: dds_processes_test.sh BIN_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
bin=$1 src=$2 work=$3
frames=300 first_part=200
domain=$((80 + (RANDOM + $$) % 20))  # 80-99: no unit test uses these, so parallel ctest runs do not collide
rm -rf "$work" && mkdir -p "$work"
sequence=$work/../test_sequences/dds_loop_${frames}_rgbd
if [ ! -d "$sequence" ]; then
  "$bin/modslam_synth" --out "$sequence.tmp$$" --frames $frames --trajectory loop >/dev/null
  mv "$sequence.tmp$$" "$sequence" 2>/dev/null || rm -rf "$sequence.tmp$$"
fi
config=$src/bringup/config/synthetic_rgbd.yaml
shm_before=$(ls /dev/shm | sort)
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.log; do echo "--- $f"; tail -20 "$f"; done; exit 1; }

"$bin/modslamd" --config "$config" --domain $domain --log-level info >"$work/daemon.log" 2>&1 &
daemon=$!; pids+=($daemon)
"$bin/modslam_record" --domain $domain --out "$work/trajectory.txt" --latency-csv "$work/latency.csv" \
  --expect $frames --timeout 120 >"$work/record.log" 2>&1 &
recorder=$!; pids+=($recorder)

"$bin/modslam_play" --domain $domain --dataset "$sequence" --rate 1.0 --max-frames $first_part \
  --wait-subscribers 20 >"$work/play1.log" 2>&1 || fail "first player exited with an error"
# Joins after 200 frames: must still receive the keyframes and map published so far (transient-local).
"$bin/modslam_record" --domain $domain --out "$work/late_trajectory.txt" --keyframes-out "$work/late_keyframes.txt" \
  --timeout 60 --idle-timeout 5 >"$work/late_record.log" 2>&1 &
late=$!; pids+=($late)
sleep 2
"$bin/modslam_play" --domain $domain --dataset "$sequence" --rate 1.0 --first-frame $first_part \
  --wait-subscribers 20 >"$work/play2.log" 2>&1 || fail "second player exited with an error"

wait $recorder || fail "recorder did not receive all $frames poses"
wait $late || fail "late recorder failed"
kill -INT $daemon
for _ in $(seq 100); do kill -0 $daemon 2>/dev/null || break; sleep 0.1; done
kill -0 $daemon 2>/dev/null && fail "modslamd still running 10 s after SIGINT"
wait $daemon || fail "modslamd exited with status $? after SIGINT"
pids=()

poses=$(grep -vc '^#' "$work/trajectory.txt" || true)
[ "$poses" -eq $frames ] || fail "recorded $poses poses of $frames frames"
first_part_stamp=$(grep -v '^#' "$sequence/rgb.txt" | sed -n "$((first_part + 1))p" | cut -d' ' -f1)
early_keyframes=$(awk -v s="${first_part_stamp:-0}" '!/^#/ && $1 < s' "$work/late_keyframes.txt" | wc -l)
[ "$early_keyframes" -gt 0 ] || fail "the late recorder received no keyframe from before it joined"
grep -Eq 'map points: [1-9]' "$work/late_record.log" || fail "the late recorder received no map points"

# The in-process reference runs paced (modslam_run's default): at the recorded rate like the player, so
# its mapping gets the same time per frame as the daemon's, but no frame is dropped.
"$bin/modslam_run" --config "$config" --dataset "$sequence" --out "$work/inprocess" --log-level warn >/dev/null
"$bin/modslam_eval" --gt "$sequence/groundtruth.txt" --est "$work/trajectory.txt" --json "$work/dds_eval.json" >/dev/null
"$bin/modslam_eval" --gt "$sequence/groundtruth.txt" --est "$work/inprocess/trajectory.txt" \
  --json "$work/inprocess_eval.json" >/dev/null
python3 - "$work/dds_eval.json" "$work/inprocess_eval.json" <<'PY' || fail "ATE over DDS not within 10% of in-process"
import json, sys
dds = json.load(open(sys.argv[1]))["ate_rmse_m"]
local = json.load(open(sys.argv[2]))["ate_rmse_m"]
print(f"ATE over DDS {100 * dds:.3f} cm, in-process {100 * local:.3f} cm")
sys.exit(0 if dds <= 1.1 * local else 1)
PY

left=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | sort) | grep -E 'fastrtps|fast_datasharing' || true)
[ -z "$left" ] || fail "shared-memory files left behind: $left"
echo "PASS: $poses poses, $early_keyframes keyframes from before the late recorder joined"
