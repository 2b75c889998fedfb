// Records a synthetic sequence to disk: renders every pose of a trajectory, applies the sensor noise models
// and writes the files in the layouts the dataset readers open: TUM RGB-D (rgb/, depth/, rgb.txt, depth.txt,
// associations.txt, groundtruth.txt) or EuRoC-like rectified stereo (mav0/cam0, mav0/cam1, ground truth),
// both with a modslam calibration.yaml. Frames are rendered and written on several threads.
//
// With walking movers, each frame shows them at its own stamp, and the sequence also holds their ground
// truth: movers.txt (every mover's pose and box size per frame), mover_coverage.txt (per frame, the fraction
// of the image showing a mover) and a mask per image (mask/ beside rgb/, or mav0/camN/mask/ beside data/;
// 8-bit PNG, 0 = the room, k + 1 = mover k). Without movers none of these files is written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"
#include "services/synthetic/textured_room_scene.hpp"
#include "services/synthetic/walking_movers.hpp"

namespace modslam::synthetic {

struct SequenceOptions {
  // Scales pixel and depth noise. 0 records the exact rendering; depth is still quantised to 16 bits and
  // missing where the sensor cannot measure (beyond range, grazing incidence).
  double noise_level = 1.0;
  std::uint64_t seed = 1;  // seeds the noise streams, one per frame and image, so output is reproducible
  unsigned threads = 0;    // frames in flight at once; 0 = one per hardware thread
};

// Stamp as it appears in TUM file names and index files: seconds with 6 decimals.
std::string tumStampName(double stamp);
// Stamp as EuRoC names it: integer nanoseconds.
std::int64_t euRoCStampNanoseconds(double stamp);

// Both return, per frame, the fraction of the (left) image's pixels that show a mover (all zero without
// movers). Both throw std::invalid_argument for an empty trajectory or unusable camera, std::runtime_error
// when a file cannot be written. The directory is created if needed; existing files of the same names are
// replaced.
std::vector<double> writeRgbdSequence(const std::filesystem::path& directory, const TexturedRoomScene& scene,
                                      const Trajectory& trajectory, const RgbdCamera& camera,
                                      const SequenceOptions& options, const WalkingMovers& movers = {});
// `calibration` must be rectified; at least two frames are needed to state the rate in sensor.yaml.
std::vector<double> writeStereoSequence(const std::filesystem::path& directory,
                                        const TexturedRoomScene& scene, const Trajectory& trajectory,
                                        const StereoCalibration& calibration, const SequenceOptions& options,
                                        const WalkingMovers& movers = {});

}  // namespace modslam::synthetic
