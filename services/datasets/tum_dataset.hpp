// Reads TUM RGB-D sequences: rgb.txt and depth.txt ("stamp path" lines) or associations.txt, optional
// groundtruth.txt. The synthetic RGB-D sequences and the shared 7-Scenes clip (camera-intrinsics.txt, depth
// in millimetres) use the same layout.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "services/datasets/dataset.hpp"

namespace modslam {

class TumDataset final : public Dataset {
 public:
  // TUM's associate.py pairs colour and depth stamps closer than this; so do we without associations.txt.
  static constexpr double kMaxAssociationGap = 0.02;

  struct FrameFiles {
    double stamp = 0;  // colour stamp, the frame's stamp
    std::filesystem::path color;
    std::filesystem::path depth;
  };

  // Frames come from associations.txt when present, else from rgb.txt and depth.txt paired by nearest stamp.
  // Calibration: `calibration_override` when given, else calibration.yaml in `root`, else 7-Scenes
  // camera-intrinsics.txt; TUM downloads carry none, so they need the override. Throws DatasetError.
  explicit TumDataset(std::filesystem::path root, const std::filesystem::path& calibration_override = {});

  std::string kind() const override { return "tum"; }
  const std::filesystem::path& root() const override { return root_; }
  const CameraCalibration& calibration() const override { return calibration_; }
  const RgbdCamera& camera() const { return std::get<RgbdCamera>(calibration_); }

  std::size_t size() const override { return frames_.size(); }
  double stamp(std::size_t index) const override { return frames_.at(index).stamp; }
  // An RgbdFrame: colour as 8-bit BGR, depth as CV_16UC1 of the colour's size (checked).
  SensorFrame load(std::size_t index) const override;
  const FrameFiles& frameFiles(std::size_t index) const { return frames_.at(index); }

  const Trajectory& groundTruth() const override { return ground_truth_; }

  // Colour images of rgb.txt left without a depth image by the association (0 with associations.txt).
  std::size_t unassociatedColorFrames() const { return unassociated_color_frames_; }

 private:
  void readAssociations(const std::filesystem::path& path);
  void associateByStamp();
  CameraCalibration findCalibration(const std::filesystem::path& calibration_override) const;

  std::filesystem::path root_;
  std::vector<FrameFiles> frames_;
  std::size_t unassociated_color_frames_ = 0;
  CameraCalibration calibration_;
  Trajectory ground_truth_;
};

}  // namespace modslam
