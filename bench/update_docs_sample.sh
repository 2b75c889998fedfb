#!/usr/bin/env bash
# Regenerates the "Sample" section of docs/benchmarks.md from a fresh modslam_bench run, so that the figures
# the documentation shows are always ones a command produced: the synthetic 600-frame RGB-D loop (rendered
# by modslam_synth, as the demo's), 3 runs beside OpenCV's RGB-D odometry. The section between the two
# `sample:` markers is replaced by the machine, the command and the report's accuracy and latency tables.
# Usage: bench/update_docs_sample.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
out=${2:-$build/bench/docs_sample}
bin=$build/bin
sequence=$PWD/build/test_sequences/synthetic_loop_600_rgbd
if [ ! -f "$sequence/groundtruth.txt" ]; then
  "$bin/modslam_synth" --out "$sequence.tmp" --frames 600 --trajectory loop
  mv "$sequence.tmp" "$sequence"
fi
command=("$bin/modslam_bench" --dataset "$sequence" --runs 3 --baselines rgbd --out "$out")
"${command[@]}"

report=$out/report.md
doc=docs/benchmarks.md
section=$(mktemp)
{
  echo "<!-- sample: begin (written by bench/update_docs_sample.sh; do not edit by hand) -->"
  echo
  echo "Written by \`bench/update_docs_sample.sh\`, which ran \`modslam_bench --dataset <synthetic_loop_600_rgbd>"
  echo "--runs 3 --baselines rgbd\` on $(nproc) cores ($(lscpu | sed -n 's/^Model name: *//p' | head -1)) on"
  echo "$(date -u +%Y-%m-%d). Its \`report.md\` tables, as the run wrote them:"
  echo
  # The accuracy table (up to the per-run line) and the latency table, each ending at its first blank line.
  awk '/^## Accuracy and time per frame/{a=1} a&&/^\| figure/{t=1} t{print} t&&/^$/{exit}' "$report"
  awk '/^## Latency per stage/{a=1} a&&/^\| stage/{t=1} t{print} t&&/^$/{exit}' "$report"
  grep -E '^Final \(after loop closure\) ATE against' "$report" || true
  echo
  echo "<!-- sample: end -->"
} >"$section"
python3 - "$doc" "$section" <<'PY'
import re, sys
doc, section = sys.argv[1], open(sys.argv[2]).read()
text = open(doc).read()
pattern = re.compile(r"<!-- sample: begin.*?<!-- sample: end -->\n", re.S)
if not pattern.search(text):
    sys.exit(f"{doc}: no '<!-- sample: begin' ... '<!-- sample: end -->' markers")
open(doc, "w").write(pattern.sub(lambda _: section, text))
PY
rm -f "$section"
echo "docs/benchmarks.md: Sample section rewritten from $report"
