// Reads KITTI odometry sequences: rectified grey stereo in image_0/ and image_1/ (%06d.png), times.txt,
// calib.txt (projection matrices P0..P3) and ground truth from poses.txt in the sequence directory or, in the
// official layout (sequences/00 next to poses/00.txt), from <root>/../../poses/<sequence>.txt.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "services/datasets/dataset.hpp"

namespace modslam {

class KittiDataset final : public Dataset {
 public:
  // Calibration: `calibration_override` when given, else from calib.txt: the camera from P0 (the image size
  // from the first left image), baseline = -P1[0][3] / P1[0][0], rectified = true. Throws DatasetError.
  explicit KittiDataset(std::filesystem::path root, const std::filesystem::path& calibration_override = {});

  std::string kind() const override { return "kitti"; }
  const std::filesystem::path& root() const override { return root_; }
  const CameraCalibration& calibration() const override { return calibration_; }
  const StereoCalibration& stereo() const { return std::get<StereoCalibration>(calibration_); }

  std::size_t size() const override { return stamps_.size(); }
  double stamp(std::size_t index) const override { return stamps_.at(index); }
  // A StereoFrame of 8-bit grey images (image_0 left, image_1 right) of the calibrated size.
  SensorFrame load(std::size_t index) const override;
  // <root>/<camera_dir>/000042.png for index 42.
  std::filesystem::path imagePath(const std::string& camera_dir, std::size_t index) const;

  // Camera-to-world poses of the left camera, one per frame, stamped from times.txt.
  const Trajectory& groundTruth() const override { return ground_truth_; }

 private:
  void readTimes();
  CameraCalibration readCalibration() const;
  void findGroundTruth();

  std::filesystem::path root_;
  std::vector<double> stamps_;
  CameraCalibration calibration_;
  Trajectory ground_truth_;
};

}  // namespace modslam
