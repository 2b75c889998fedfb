#!/usr/bin/env bash
# Tracking latency on this machine: runs modslam_run --unpaced (tracking + mapping threads, every frame, as
# fast as they keep up) on the synthetic RGB-D and stereo loops and, when present, the shared 7-Scenes and EuRoC
# clips, and prints per-stage p50/p99 from each run's timings.json. Run on an otherwise idle machine.
# Usage: bench/tracking_latency.sh [BUILD_DIR]   (default build/release)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
bin=$build/bin
shared=../shared/data
out=$build/bench/tracking
mkdir -p "$out"

runs=()
for kind in rgbd stereo; do
  sequence=$build/bench/synthetic_loop_600_$kind
  flag=""; [ $kind = stereo ] && flag=--stereo
  [ -d "$sequence" ] || "$bin/modslam_synth" --out "$sequence" --frames 600 --trajectory loop $flag >/dev/null
  runs+=("synthetic_$kind|bringup/config/synthetic_$kind.yaml|$sequence")
done
if [ -d "$shared/7scenes_tsdf1000" ]; then runs+=("7scenes|bringup/config/7scenes.yaml|$shared/7scenes_tsdf1000")
else echo "note: $shared/7scenes_tsdf1000 not found; skipping the real RGB-D clip"; fi
if [ -d "$shared/euroc_v101_micro" ]; then runs+=("euroc|bringup/config/euroc.yaml|$shared/euroc_v101_micro")
else echo "note: $shared/euroc_v101_micro not found; skipping the real stereo clip"; fi

for run in "${runs[@]}"; do
  IFS='|' read -r name config dataset <<<"$run"
  "$bin/modslam_run" --config "$config" --dataset "$dataset" --out "$out/$name" --unpaced --log-level warn \
    >"$out/$name.log"
done

python3 - "$out" "${runs[@]}" <<'PY'
import json, sys
out = sys.argv[1]
print(f"{'run':16} {'frames':>6} {'features p50':>12} {'p99':>7} {'tracking p50':>12} {'p99':>7} {'ATE cm':>7}")
for run in sys.argv[2:]:
    name = run.split('|')[0]
    t = json.load(open(f"{out}/{name}/timings.json"))
    s = t["summary_ms"]
    try:
        ate = f'{100 * json.load(open(f"{out}/{name}/evaluation.json"))["ate_rmse_m"]:.2f}'
    except FileNotFoundError:
        ate = "-"
    print(f"{name:16} {t['frames_tracked']:>6} {s['features']['p50_ms']:>12.2f} {s['features']['p99_ms']:>7.2f} "
          f"{s['tracking']['p50_ms']:>12.2f} {s['tracking']['p99_ms']:>7.2f} {ate:>7}")
PY
