#!/usr/bin/env bash
# DDS latency on this machine (issue 4): modslamd, modslam_play and modslam_record as separate processes,
# 640x480 RGB-D at 30 Hz from a synthetic sequence. Reports frame published -> pose received (end to end)
# and frame published -> frame received by modslamd (transport alone), both on the host monotonic clock.
# Run on an otherwise idle machine. Usage: bench/dds_latency.sh [BUILD_DIR] [FRAMES] [--udp]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
frames=${2:-600}
bin=$build/bin
out=$build/bench/dds_latency
mkdir -p "$out"
profile_args=()
if [ "${3:-}" = "--udp" ]; then
  profile_args=(--dds-profile bringup/dds/profiles.xml --dds-participant-profile modslam_udp_loopback)
fi
sequence=$build/bench/synthetic_loop_${frames}_rgbd
[ -d "$sequence" ] || "$bin/modslam_synth" --out "$sequence" --frames "$frames" --trajectory loop >/dev/null
domain=$((230 + RANDOM % 3))

"$bin/modslamd" --config bringup/config/synthetic_rgbd.yaml --domain $domain "${profile_args[@]}" \
  --log-level warn >"$out/daemon.log" 2>&1 &
daemon=$!
trap 'kill $daemon 2>/dev/null || true' EXIT
"$bin/modslam_record" --domain $domain "${profile_args[@]}" --out "$out/trajectory.txt" \
  --latency-csv "$out/latency.csv" --summary-json "$out/summary.json" --expect "$frames" --timeout 300 \
  >"$out/record.log" 2>&1 &
recorder=$!
"$bin/modslam_play" --domain $domain "${profile_args[@]}" --dataset "$sequence" --rate 1.0 \
  --wait-subscribers 20 >"$out/play.log" 2>&1
wait $recorder || echo "note: the recorder did not receive every pose (see $out/record.log)"
kill -INT $daemon && wait $daemon
trap - EXIT

python3 - "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"poses received: {s['poses']}")
for key, label in (("end_to_end_ms", "frame published -> pose received"),
                   ("frame_transport_ms", "frame published -> frame received (transport)")):
    v = s[key]
    print(f"{label:48} p50 {v['p50_ms']:6.2f}  p90 {v['p90_ms']:6.2f}  p99 {v['p99_ms']:6.2f}  "
          f"max {v['max_ms']:6.2f} ms")
PY
tail -n 3 "$out/play.log"
