#!/usr/bin/env bash
# Mapping group on this machine: each sequence runs twice with the same composition, with local mapping and
# as the tracking-only baseline (--insertion-only-mapping), both without loop closing, and the table compares tracking-step latency,
# ATE, map size and mapping time per keyframe (local BA separately). Frames are paced at the recorded rate
# (--realtime), as a live camera delivers them, so tracking and mapping share the cores the way they do in
# the service; the tracking p99 ratio is the non-blocking figure of issue 5. Run on an otherwise idle machine.
# p99 of a few hundred frames moves by a third between identical runs on this machine, so every run is
# repeated REPEATS times (default 3) and the table shows each mode's run with the median tracking p99.
# Usage: [REPEATS=N] bench/mapping_latency.sh [BUILD_DIR] [--as-fast-as-possible]   (default build/release)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
pace=--realtime
[ "${2:-}" = "--as-fast-as-possible" ] && pace=""
bin=$build/bin
shared=../shared/data
out=$build/bench/mapping
repeats=${REPEATS:-3}
mkdir -p "$out"

runs=()
for trajectory in loop figure8; do
  sequence=$build/bench/synthetic_${trajectory}_600_rgbd
  [ -d "$sequence" ] || "$bin/modslam_synth" --out "$sequence" --frames 600 --trajectory $trajectory >/dev/null
  runs+=("synthetic_$trajectory|bringup/config/synthetic_rgbd.yaml|$sequence")
done
if [ -d "$shared/7scenes_tsdf1000" ]; then runs+=("7scenes|bringup/config/7scenes.yaml|$shared/7scenes_tsdf1000")
else echo "note: $shared/7scenes_tsdf1000 not found; skipping the real RGB-D clip"; fi
if [ -d "$shared/euroc_v101_micro" ]; then runs+=("euroc|bringup/config/euroc.yaml|$shared/euroc_v101_micro")
else echo "note: $shared/euroc_v101_micro not found; skipping the real stereo clip"; fi

for run in "${runs[@]}"; do
  IFS='|' read -r name config dataset <<<"$run"
  for repeat in $(seq 1 "$repeats"); do
    for mode in tracking_only mapping; do
      flag=--no-loop-closing; [ $mode = tracking_only ] && flag="--insertion-only-mapping --no-loop-closing"
      "$bin/modslam_run" --config "$config" --dataset "$dataset" --out "$out/$name.$mode.$repeat" $pace $flag \
        --log-level warn >"$out/$name.$mode.$repeat.log"
    done
  done
done

python3 - "$out" "$repeats" "${runs[@]}" <<'PY'
import json, sys
out, repeats = sys.argv[1], int(sys.argv[2])
print(f"{'run':17} {'mode':13} {'frames':>6} {'track p50':>9} {'p99':>6} {'ATE cm':>7} {'KFs':>4} {'points':>6}"
      f" {'map mean':>8} {'p50':>6} {'CPU mean':>8} {'BA p50':>6} {'BA n':>5} {'intr':>4}")
for run in sys.argv[3:]:
    name = run.split('|')[0]
    p99 = {}
    for mode in ("tracking_only", "mapping"):
        runs = [(json.load(open(f"{out}/{name}.{mode}.{r}/timings.json")), r) for r in range(1, repeats + 1)]
        runs.sort(key=lambda tr: tr[0]["summary_ms"]["tracking"]["p99_ms"])
        t, r = runs[len(runs) // 2]
        s = t["summary_ms"]["tracking"]
        p99[mode] = s["p99_ms"]
        all_p99 = "/".join(f'{x["summary_ms"]["tracking"]["p99_ms"]:.1f}' for x, _ in runs)
        try:
            ate = f'{100 * json.load(open(f"{out}/{name}.{mode}.{r}/evaluation.json"))["ate_rmse_m"]:.2f}'
        except FileNotFoundError:
            ate = "-"
        m = t["mapping"]
        ba = m["bundle_adjustment_ms"]
        print(f"{name:17} {mode:13} {t['frames_tracked']:>6} {s['p50_ms']:>9.2f} {s['p99_ms']:>6.2f} {ate:>7}"
              f" {t['keyframes']:>4} {t.get('map_points', 0):>6} {m['keyframe_ms']['mean_ms']:>8.1f}"
              f" {m['keyframe_ms']['p50_ms']:>6.1f} {m['keyframe_cpu_ms']['mean_ms']:>8.1f} {ba['p50_ms']:>6.1f}"
              f" {ba['count']:>5} {m['counts'].get('bundle_adjustments_interrupted', 0):>4}  p99 of runs {all_p99}")
    print(f"{'':17} median tracking p99 with / without mapping: {p99['mapping'] / p99['tracking_only']:.2f}")
PY
