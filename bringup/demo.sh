#!/usr/bin/env bash
# The main job on the built-in default: installs what is missing, builds Release, renders the default
# synthetic sequence (once; it is cached in build/demo/), runs it through modslam and prints accuracy and
# timing, then benchmarks it (modslam_bench: 3 runs beside OpenCV's RGB-D odometry) and prints the summary
# table; the report with plots is build/demo/bench_<trajectory>_<frames>/report.md.
# Usage: bringup/demo.sh [--frames N] [--trajectory loop|line|figure8|shake]
set -euo pipefail
cd "$(dirname "$0")/.."
frames=600
trajectory=loop
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) frames=$2; shift 2 ;;
    --trajectory) trajectory=$2; shift 2 ;;
    *) echo "demo.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done

bringup/install-deps.sh
bringup/build.sh release
bin=build/release/bin
sequence=build/demo/synthetic_${trajectory}_${frames}
# odometry.txt came later than the rest: a sequence cached without it is rendered again.
if [ ! -f "$sequence/groundtruth.txt" ] || [ ! -f "$sequence/odometry.txt" ]; then
  echo "== rendering the synthetic '$trajectory' sequence ($frames frames) into $sequence"
  "$bin/modslam_synth" --out "$sequence" --frames "$frames" --trajectory "$trajectory"
fi

config=bringup/config/synthetic_rgbd.yaml
# modslam_run's default pacing: at the camera's rate, as a live sensor delivers frames, but waiting rather than
# dropping if tracking falls behind. Fed faster, the mapping and loop-closing threads (idle priority on a
# small machine) would see the camera move farther between the keyframes they can take.
echo "== running $config on $sequence (tracking, mapping and loop-closing threads; frames at the recorded 30 Hz)"
"$bin/modslam_run" --config "$config" --dataset "$sequence" --out build/demo/run_${trajectory}_${frames}

echo "== benchmarking it: 3 runs at 30 Hz beside OpenCV's RGB-D odometry (modslam_bench; about 3 minutes)"
"$bin/modslam_bench" --dataset "$sequence" --config "$config" --runs 3 --out build/demo/bench_${trajectory}_${frames}
