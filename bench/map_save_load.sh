#!/usr/bin/env bash
# Map file figures (issue 17): maps a sequence and saves it (keyframes, landmarks, file size, write time),
# then starts a second run from the file in localisation mode and reports the load time, the first frame's
# tracking time (its relocalisation) and the whole second process's wall time; the file's sha256 before and
# after shows the localisation run left it byte-identical.
# Usage: bench/map_save_load.sh BUILD_DIR [DATASET] [CONFIG] [FRAMES]
#   default: the shared 7-Scenes clip (all 1000 frames) when present, else the synthetic 600-frame loop.
set -euo pipefail
bin=$1/bin
dataset=${2:-../shared/data/7scenes_tsdf1000}
config=${3:-bringup/config/7scenes.yaml}
frames=${4:-0}
if [ ! -d "$dataset" ]; then
  echo "$dataset not found: using the synthetic loop instead"
  dataset=$1/demo_map_bench/synthetic_loop_600
  config=bringup/config/synthetic_rgbd.yaml
  [ -f "$dataset/groundtruth.txt" ] || "$bin/modslam_synth" --out "$dataset" --frames 600 --trajectory loop >/dev/null
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin/modslam_run" --config "$config" --dataset "$dataset" --out "$work/map" --max-frames "$frames" \
  --save-map "$work/map.db" --log-level warn >"$work/map.log"
grep -E "^keyframes:|^map: saved" "$work/map.log"
"$bin/modslam_map" "$work/map.db" | sed -n 4p
before=$(sha256sum "$work/map.db" | cut -d' ' -f1)
start=$(date +%s.%N)
"$bin/modslam_run" --config "$config" --dataset "$dataset" --out "$work/localise" --max-frames 1 --sequential \
  --map "$work/map.db" --localization --log-level warn >"$work/localise.log"
end=$(date +%s.%N)
after=$(sha256sum "$work/map.db" | cut -d' ' -f1)
grep -E "^map: loaded|^first pose" "$work/localise.log"
python3 - "$work/localise/timings.json" "$start" "$end" <<'PY'
import json, sys
frame = json.load(open(sys.argv[1]))["frames"][0]
print(f"first frame: {frame['state']} with {frame['inliers']} inliers, tracking {frame['tracking_ms']:.1f} ms; "
      f"the whole localisation process (start, load, relocalise, write outputs): "
      f"{float(sys.argv[3]) - float(sys.argv[2]):.2f} s")
PY
echo "sha256 before $before"
echo "sha256 after  $after ($([ "$before" = "$after" ] && echo identical || echo CHANGED))"
