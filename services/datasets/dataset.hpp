// One interface over every recorded sequence modslam reads: TUM RGB-D (and the synthetic sequences, which use
// its layout), EuRoC MAV stereo and KITTI odometry. A dataset yields timestamped frames, the calibration and,
// when the dataset has it, ground truth of the camera (T_world_camera, TUM convention).
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"
#include "core/sensor/measurement.hpp"

namespace modslam {

// Thrown for missing files, unreadable images and malformed lines; the message names the file (and line).
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Dataset {
 public:
  virtual ~Dataset() = default;

  // Short kind, e.g. "tum", "euroc", "kitti".
  virtual std::string kind() const = 0;
  virtual const std::filesystem::path& root() const = 0;
  virtual const CameraCalibration& calibration() const = 0;

  virtual std::size_t size() const = 0;
  // Sensor stamp of frame i in seconds (monotonic over i).
  virtual double stamp(std::size_t index) const = 0;
  // Loads frame i from disk. Throws DatasetError when a file is missing or cannot be decoded.
  virtual SensorFrame load(std::size_t index) const = 0;

  // Ground truth of the camera, possibly sparser or offset in time from the frames; empty if unknown.
  virtual const Trajectory& groundTruth() const = 0;
};

// Opens `directory`, recognising its layout (TUM/synthetic, EuRoC, KITTI). `calibration_override`, when not
// empty, is a modslam calibration YAML used instead of the one the dataset carries (or for datasets, like TUM
// downloads, that carry none). Throws DatasetError saying what was looked for.
std::unique_ptr<Dataset> openDataset(const std::filesystem::path& directory,
                                     const std::filesystem::path& calibration_override = {});

}  // namespace modslam
