// Reads EuRoC MAV stereo sequences: mav0/cam{0,1}/data.csv ("timestamp [ns],filename"), their data/*.png and
// sensor.yaml (intrinsics, radtan distortion, T_BS), and ground truth from groundtruth_cam0_tum.txt or
// mav0/state_groundtruth_estimate0/data.csv. The synthetic stereo sequences use this layout too, adding a
// calibration.yaml of their rectified rig.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "core/geometry/se3.hpp"
#include "services/datasets/dataset.hpp"

namespace modslam {

// One camera as its sensor.yaml describes it.
struct EurocCamera {
  PinholeCamera camera;
  SE3 T_body_camera;  // T_BS: maps camera points into the body (IMU) frame
};

// Reads a sensor.yaml, including OpenCV's "%YAML:1.0" first line. Throws DatasetError naming file and key.
EurocCamera readEurocCameraSensor(const std::filesystem::path& sensor_yaml);

// Reads a state_groundtruth_estimate0/data.csv (ns, p xyz, q wxyz, further columns ignored), which gives the
// body pose T_W_B, and moves it to the camera: T_W_C = T_W_B * T_B_C. Throws DatasetError naming file:line.
Trajectory readEurocGroundTruth(const std::filesystem::path& csv, const SE3& T_body_camera);

class EurocDataset final : public Dataset {
 public:
  struct FrameFiles {
    std::uint64_t stamp_ns = 0;
    std::filesystem::path left;
    std::filesystem::path right;
  };

  // Frames are the cam0/cam1 images with identical stamps; the others are skipped and counted.
  // Calibration: `calibration_override` when given, else calibration.yaml in `root`, else the raw rig from
  // the two sensor.yaml files (T_left_right = T_BS0^-1 * T_BS1, rectified = false).
  // Ground truth of cam0: groundtruth_cam0_tum.txt in `root`, else built from the state ground-truth csv.
  explicit EurocDataset(std::filesystem::path root, const std::filesystem::path& calibration_override = {});

  std::string kind() const override { return "euroc"; }
  const std::filesystem::path& root() const override { return root_; }
  const CameraCalibration& calibration() const override { return calibration_; }
  const StereoCalibration& stereo() const { return std::get<StereoCalibration>(calibration_); }

  std::size_t size() const override { return frames_.size(); }
  double stamp(std::size_t index) const override;
  // A StereoFrame of 8-bit grey images, each checked against its camera's calibrated size.
  SensorFrame load(std::size_t index) const override;
  const FrameFiles& frameFiles(std::size_t index) const { return frames_.at(index); }

  const Trajectory& groundTruth() const override { return ground_truth_; }

  // cam0 and cam1 images without a partner of the same stamp.
  std::size_t unpairedImages() const { return unpaired_images_; }

 private:
  void pairCameras();
  CameraCalibration findCalibration(const std::filesystem::path& calibration_override) const;
  void findGroundTruth();

  std::filesystem::path root_;
  std::vector<FrameFiles> frames_;
  std::size_t unpaired_images_ = 0;
  CameraCalibration calibration_;
  Trajectory ground_truth_;
};

}  // namespace modslam
