// Runs the pipeline for modslam_bench, once per call, each run in fresh processes so that its CPU time and
// peak memory are its own: in-process (modslam_run, all thread groups in one process), or as the three DDS
// processes a deployment runs (modslam_play -> modslamd -> modslam_record, on a private domain). Either way
// the run's folder ends up with modslam_run's outputs (trajectory.txt, final_trajectory.txt, keyframes.txt,
// timings.json), which the report reads.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "services/benchmarking/child_process.hpp"
#include "services/offline/dataset_runner.hpp"

namespace modslam {

enum class BenchmarkMode { inprocess, dds };
const char* benchmarkModeName(BenchmarkMode mode);

struct BenchmarkSettings {
  std::filesystem::path dataset, config, out;
  std::filesystem::path binaries;  // folder holding modslam_run, modslamd, modslam_play, modslam_record
  BenchmarkMode mode = BenchmarkMode::inprocess;
  int runs = 3;
  // How frames reach the pipeline (dataset_runner.hpp). Realtime, the default: at the recorded rate into the
  // live drop_oldest queue, as a live camera delivers them (a slow stage then drops frames); dds mode is
  // always realtime (the player paces frames into the daemon's live queue). In process, also paced (the
  // recorded rate, nothing dropped: modslam_run's default) or unpaced (as fast as tracking takes them; fps
  // is then the throughput).
  Pacing pacing = Pacing::kRealtime;
  std::size_t max_frames = 0;  // 0 = all
  // Each run goes to out/runs_folder/<index>: a second composition's runs (--compare-config) get a folder of
  // their own, so that no file of one (an RTAB-Map-style long-term memory database) lands beside the other's.
  std::string runs_folder = "runs";
};

struct ProcessRecord {
  std::string name;
  ProcessUsage usage;
};

struct RunRecord {
  int index = 0;
  // modslam_run's outputs (in dds mode written by modslam_record --run-out from modslamd's topics).
  std::filesystem::path directory;
  std::vector<ProcessRecord> processes;
  // dds mode: the subscriber's per-pose latency CSV (modslam_record).
  std::filesystem::path received_latency_csv;
  bool succeeded = false;
  std::string failure;  // why not, with the log file to read
};

// Run `index` (0-based) into settings.out/settings.runs_folder/<index>. Never throws for a failed run: the
// record says why.
RunRecord runPipelineOnce(const BenchmarkSettings& settings, int index, std::size_t frames_in_dataset);

}  // namespace modslam
