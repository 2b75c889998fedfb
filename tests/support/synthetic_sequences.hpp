// Synthetic sequences for tests, rendered once per build tree and reused (rendering 600 frames takes tens of
// seconds). A sequence is written to a temporary folder and renamed into place, so concurrent test
// processes never see a half-written one.
#pragma once

#include <filesystem>
#include <string>
#include <unistd.h>

#include "services/synthetic/sequence_writer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/walking_movers.hpp"

namespace modslam::testing {

// `frames` sets the trajectory's length (and so its speed); `keep` renders only its first frames (0 = all).
// `movers` people walk in front of the camera (mover seed 1), planned over all `frames` so that a kept
// prefix shows them exactly as the whole sequence does. `laps` and `dwell_seconds` as
// makeSyntheticTrajectory.
inline std::filesystem::path cachedSyntheticSequence(const std::string& trajectory, int frames, bool stereo,
                                                     double noise = 1.0, int keep = 0, int movers = 0,
                                                     int laps = 1, double dwell_seconds = 0) {
  const std::string name =
      "synthetic_" + trajectory + "_" + std::to_string(frames) + (stereo ? "_stereo" : "_rgbd") + "_noise" +
      std::to_string(static_cast<int>(noise * 100)) + (keep > 0 ? "_first" + std::to_string(keep) : "") +
      (movers > 0 ? "_movers" + std::to_string(movers) : "") +
      (laps > 1 ? "_laps" + std::to_string(laps) : "") +
      (dwell_seconds > 0 ? "_dwell" + std::to_string(static_cast<int>(dwell_seconds * 1000)) + "ms" : "");
  const auto root = std::filesystem::path(MODSLAM_BINARY_DIR) / "test_sequences";
  const auto directory = root / name;
  if (std::filesystem::exists(directory)) return directory;  // only complete sequences are renamed into place
  const auto staging = root / (name + ".tmp" + std::to_string(::getpid()));
  std::filesystem::remove_all(staging);
  const synthetic::TexturedRoomScene scene(1);
  Trajectory poses = synthetic::makeSyntheticTrajectory(synthetic::parseTrajectoryKind(trajectory), frames,
                                                        30.0, laps, dwell_seconds);
  synthetic::MoverOptions mover_options;
  mover_options.count = movers;
  const synthetic::WalkingMovers walking(scene, poses, synthetic::syntheticRgbdCamera().camera,
                                         mover_options);
  if (keep > 0 && keep < frames) poses.resize(keep);
  synthetic::SequenceOptions options;
  options.noise_level = noise;
  if (stereo)
    synthetic::writeStereoSequence(staging, scene, poses, synthetic::syntheticStereoCalibration(), options,
                                   walking);
  else
    synthetic::writeRgbdSequence(staging, scene, poses, synthetic::syntheticRgbdCamera(), options, walking);
  std::error_code ignored;
  std::filesystem::rename(staging, directory, ignored);  // another process may have won the race: fine
  std::filesystem::remove_all(staging, ignored);
  return directory;
}

}  // namespace modslam::testing
