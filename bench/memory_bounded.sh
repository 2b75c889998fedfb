#!/usr/bin/env bash
# Bounded cost of the RTAB-Map-style composition's memory over a long run: renders (once) 6000 frames of the
# synthetic loop flown 3 times, the camera holding still for 5 s at the start of each lap (rehearsal merges
# those frames into one heavy location that stays in working memory, as a robot waiting at its dock), and
# runs bringup/config/synthetic_rgbd_rtabmap_bounded.yaml (working memory 100, time budget 100 ms) over it,
# sequentially (every frame and location processed; the memory's decisions depend on the machine only
# through the time budget). A lap has about 130 locations, more than working memory holds, so a place is
# found again only after its locations come back from long-term memory.
# Prints: working memory's largest size against its limit plus the retrieval allowance, long-term memory's
# growth, the vocabulary's size, the iteration time's p99 against the budget + 20%, the mean iteration time
# (wall and thread CPU) per 1000 frames and its ratios (last / first 1000, and each 1000 / the same 1000 of
# the previous lap), the loops closed with a retrieved location, and sqlite3's integrity check of the
# database. Run on an otherwise idle machine: wall times include whatever else the cores run.
# Usage: bench/memory_bounded.sh [BUILD_DIR] [OUT_DIR]   (defaults build/release, BUILD_DIR/bench/memory)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
out=${2:-$build/bench/memory}
bin=$build/bin
config=bringup/config/synthetic_rgbd_rtabmap_bounded.yaml
sequence=$out/synthetic_loop_3laps_dwell
mkdir -p "$out"

[ -f "$sequence/groundtruth.txt" ] ||
  "$bin/modslam_synth" --out "$sequence" --trajectory loop --frames 6000 --laps 3 --dwell 5
rm -rf "$out/run"
"$bin/modslam_run" --config "$config" --dataset "$sequence" --out "$out/run" --sequential --log-level warn \
  >"$out/run.log"
tail -n 4 "$out/run.log"

integrity=$(sqlite3 "$out/run/long_term_memory.db" "PRAGMA integrity_check;")
counts=$(sqlite3 "$out/run/long_term_memory.db" \
  "SELECT (SELECT count(*) FROM locations) || ' locations, ' || (SELECT count(*) FROM links) || ' links';")
echo "long_term_memory.db: integrity_check $integrity; $counts"

python3 - "$out/run/timings.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
memory = t["memory"]
iterations = memory["per_iteration"]
fps = 30.0  # modslam_synth's default rate: frame k has stamp k / 30
def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]
limit, budget, allowance = 100, 100.0, 2  # the config's max_working_memory, time_budget_ms; max_retrieved
largest = memory["working_memory_max"]
print(f"working memory: at most {largest} (limit {limit} + retrieval allowance {allowance}: "
      f"{'within' if largest <= limit + allowance else 'OVER'})")
ltm = [i["long_term_memory"] for i in iterations]
print(f"long-term memory: {ltm[len(ltm) // 4]} after a quarter of the run, {ltm[len(ltm) // 2]} at half, "
      f"{ltm[-1]} at the end; {memory['transferred']} transferred, {memory['retrieved']} retrieved, "
      f"{memory['merged']} merged by rehearsal")
words = [i["vocabulary_words"] for i in iterations]
print(f"vocabulary: {words[len(words) // 4]} words after a quarter of the run, {words[len(words) // 2]} at "
      f"half, {words[-1]} at the end, at most {memory['vocabulary_words_max']} (it forgets the words of "
      f"locations transferred or merged)")
wall = [i["total_ms"] for i in iterations]
p99 = pct(wall, 0.99)
print(f"iteration time: p50 {pct(wall, 0.5):.1f} ms, p99 {p99:.1f} ms, max {max(wall):.1f} ms "
      f"(budget {budget:.0f} ms + 20% = {1.2 * budget:.0f} ms: p99 {'within' if p99 <= 1.2 * budget else 'OVER'})")
blocks = []
for b in range(6):
    block = [i for i in iterations if b * 1000 / fps <= i["stamp"] < (b + 1) * 1000 / fps]
    if not block: continue
    mean_wall = sum(i["total_ms"] for i in block) / len(block)
    mean_cpu = sum(i["cpu_ms"] for i in block) / len(block)
    blocks.append((b, mean_wall, mean_cpu, max(i["working_memory"] for i in block)))
    print(f"  frames {b * 1000}-{(b + 1) * 1000 - 1}: {len(block)} iterations, mean {mean_wall:.1f} ms wall, "
          f"{mean_cpu:.1f} ms CPU, working memory up to {blocks[-1][3]}")
first, last = blocks[0], blocks[-1]
print(f"last 1000 frames / first 1000: {last[1] / first[1]:.2f} wall, {last[2] / first[2]:.2f} CPU")
full = next((b for b in blocks if b[3] >= limit), None)
if full and full is not last:
    print(f"last 1000 frames / first 1000 with working memory full (frames {full[0] * 1000}-): "
          f"{last[1] / full[1]:.2f} wall, {last[2] / full[2]:.2f} CPU")
# A lap is 2000 frames: the first has no loop, and within a later lap the cost follows the place (how many
# loops close there, how far their corrections move the locations). Like with like: the same 1000 frames
# of the previous lap, once working memory is full and loops close.
for b, mean_wall, mean_cpu, _ in blocks:
    before = next((p for p in blocks if p[0] == b - 2), None)
    if before and before[0] >= 2:
        print(f"frames {b * 1000}-{(b + 1) * 1000 - 1} / the same frames of the previous lap "
              f"({before[0] * 1000}-{(before[0] + 1) * 1000 - 1}): {mean_wall / before[1]:.2f} wall, "
              f"{mean_cpu / before[2]:.2f} CPU")
print(f"loops: {memory['loops_closed']} closed, {memory['loops_closed_with_retrieved']} with a location "
      f"retrieved from long-term memory")
PY
