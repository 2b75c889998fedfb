#!/usr/bin/env bash
# Loop-closing group on this machine: the synthetic loop (rendered here; the camera returns to its start) and,
# when present, the shared 7-Scenes clip run at the recorded rate (--realtime) with the full composition and
# without its loop-closing group. The table gives place recognition per keyframe (words, database lookup,
# hypotheses; wall time and the loop-closing thread's CPU time, since it runs at idle priority), every loop closed (verification, fusion, essential graph, global BA), and the tracking step's
# p50/p99 over the whole run and over the frames tracked while a correction was being computed and applied
# (from the keyframe that closed the loop to 0.5 s after its global BA ended, in sensor time). Run on an
# otherwise idle machine; REPEATS (default 1) repeats each run.
# Usage: [REPEATS=N] bench/loop_closing_latency.sh [BUILD_DIR]   (default build/release)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
bin=$build/bin
repeats=${REPEATS:-1}
out=$build/bench/loop_closing
shared=../shared/data
mkdir -p "$out"

[ -d "$out/synthetic_loop" ] || "$bin/modslam_synth" --out "$out/synthetic_loop" --trajectory loop --frames 600
runs=("synthetic_loop|bringup/config/synthetic_rgbd.yaml|$out/synthetic_loop")
if [ -d "$shared/7scenes_tsdf1000" ]; then runs+=("7scenes|bringup/config/7scenes.yaml|$shared/7scenes_tsdf1000")
else echo "note: $shared/7scenes_tsdf1000 not found; skipping the real RGB-D clip"; fi

for run in "${runs[@]}"; do
  IFS='|' read -r name config dataset <<<"$run"
  for repeat in $(seq 1 "$repeats"); do
    for mode in loop_closing no_loop_closing; do
      flag=""; [ $mode = no_loop_closing ] && flag=--no-loop-closing
      "$bin/modslam_run" --config "$config" --dataset "$dataset" --out "$out/$name.$mode.$repeat" --realtime \
        $flag --log-level warn >"$out/$name.$mode.$repeat.log"
    done
  done
done

python3 - "$out" "$repeats" "${runs[@]}" <<'PY'
import json, sys
out, repeats = sys.argv[1], int(sys.argv[2])
def pct(values, q):
    if not values: return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]
for run in sys.argv[3:]:
    name = run.split('|')[0]
    for r in range(1, repeats + 1):
        for mode in ("loop_closing", "no_loop_closing"):
            t = json.load(open(f"{out}/{name}.{mode}.{r}/timings.json"))
            try:
                ate = f'{100 * json.load(open(f"{out}/{name}.{mode}.{r}/evaluation.json"))["ate_rmse_m"]:.2f} cm'
            except FileNotFoundError:
                ate = "-"
            s = t["summary_ms"]["tracking"]
            print(f"{name} {mode} run {r}: {t['frames_tracked']} frames tracked, {t['keyframes']} keyframes, "
                  f"ATE {ate}; tracking p50 {s['p50_ms']:.2f} ms, p99 {s['p99_ms']:.2f} ms")
            lc = t["loop_closing"]
            if lc["keyframes_looked_up"] == 0: continue
            p, c = lc["place_recognition_ms"], lc["place_recognition_cpu_ms"]
            print(f"  place recognition per keyframe ({lc['keyframes_looked_up']}): wall p50 {p['p50_ms']:.2f} ms, "
                  f"p90 {p['p90_ms']:.2f}, p99 {p['p99_ms']:.2f}, max {p['max_ms']:.2f}; thread CPU p50 "
                  f"{c['p50_ms']:.2f}, p90 {c['p90_ms']:.2f}, p99 {c['p99_ms']:.2f}")
            for loop in lc["loops"]:
                end = loop["stamp"] + (loop["total_ms"] + loop["global_adjustment_ms"]) / 1000 + 0.5
                during = [f["tracking_ms"] for f in t["frames"]
                          if "tracking_ms" in f and loop["stamp"] <= f["stamp"] <= end]
                print(f"  loop at {loop['stamp']:.2f} s, keyframe {loop['keyframe']} <-> {loop['loop_keyframe']} "
                      f"({loop['map_keyframes']} keyframes): verification {loop['verification_ms']:.1f} ms + "
                      f"fusion {loop['fusion_ms']:.1f} + essential graph {loop['essential_graph_ms']:.1f} = "
                      f"{loop['total_ms']:.1f} ms; global BA {loop['global_adjustment_ms']:.0f} ms; tracking "
                      f"during it ({len(during)} frames): p50 {pct(during, 0.5):.2f} ms, p99 {pct(during, 0.99):.2f}"
                      f", max {max(during) if during else float('nan'):.2f}")
PY
