#include "services/datasets/kitti_dataset.hpp"

#include <array>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/Core>
#include <opencv2/imgcodecs.hpp>

#include "services/datasets/dataset_files.hpp"

namespace modslam {

namespace {

using dataset_files::failAt;
using dataset_files::parseDouble;
using dataset_files::splitFields;

using Row12 = std::array<double, 12>;

// Exactly twelve numbers from `fields` starting at `first`, or nullopt.
std::optional<Row12> twelveNumbers(const std::vector<std::string>& fields, std::size_t first) {
  if (fields.size() != first + 12) return std::nullopt;
  Row12 values;
  for (std::size_t i = 0; i < 12; ++i) {
    const auto value = parseDouble(fields[first + i]);
    if (!value) return std::nullopt;
    values[i] = *value;
  }
  return values;
}

}  // namespace

KittiDataset::KittiDataset(std::filesystem::path root, const std::filesystem::path& calibration_override)
    : root_(std::move(root)) {
  readTimes();
  if (calibration_override.empty()) {
    calibration_ = readCalibration();
  } else {
    calibration_ = dataset_files::loadCalibrationFile(calibration_override);
    if (!std::holds_alternative<StereoCalibration>(calibration_))
      throw DatasetError(calibration_override.string() + ": an RGB-D calibration, but " + root_.string() +
                         " is a stereo (KITTI layout) sequence");
  }
  findGroundTruth();
}

void KittiDataset::readTimes() {
  const std::filesystem::path path = root_ / "times.txt";
  for (const auto& line : dataset_files::readTextLines(path, "KITTI frame times")) {
    const auto fields = splitFields(line.text);
    const auto stamp = fields.size() == 1 ? parseDouble(fields[0]) : std::nullopt;
    if (!stamp) failAt(path, line.number, "expected 'timestamp' (seconds, one per frame)");
    dataset_files::requireIncreasing(stamps_.empty() ? nullptr : &stamps_.back(), *stamp, path, line.number);
    stamps_.push_back(*stamp);
  }
  if (stamps_.empty()) throw DatasetError(path.string() + ": no frames");
}

CameraCalibration KittiDataset::readCalibration() const {
  const std::filesystem::path path = root_ / "calib.txt";
  std::map<std::string, Row12> projections;
  for (const auto& line : dataset_files::readTextLines(path, "KITTI projection matrices")) {
    const auto fields = splitFields(line.text);
    if (fields.empty() || fields[0].size() < 2 || fields[0].back() != ':')
      failAt(path, line.number, "expected 'NAME: values'");
    const std::string name = fields[0].substr(0, fields[0].size() - 1);
    // Only the projection matrices matter here; Tr (velodyne to camera) and the like are skipped.
    if (name.size() != 2 || name[0] != 'P') continue;
    const auto values = twelveNumbers(fields, 1);
    if (!values) failAt(path, line.number, "expected '" + name + ": 12 values' (3x4 row-major)");
    projections[name] = *values;
  }
  for (const char* name : {"P0", "P1"})
    if (!projections.count(name)) throw DatasetError(path.string() + ": missing " + name);
  const Row12& p0 = projections["P0"];
  const Row12& p1 = projections["P1"];
  const double baseline = -p1[3] / p1[0];
  if (!(baseline > 0))
    throw DatasetError(path.string() + ": P1 gives baseline " + std::to_string(baseline) +
                       " m; the right camera must be to the right of the left");
  const cv::Mat first = dataset_files::readImage(imagePath("image_0", 0), cv::IMREAD_GRAYSCALE);
  StereoCalibration stereo;
  try {
    stereo.rig.left = PinholeCamera(first.cols, first.rows, p0[0], p0[5], p0[2], p0[6]);
  } catch (const std::invalid_argument& e) {
    throw DatasetError(path.string() + ": P0: " + e.what());
  }
  stereo.rig.right = stereo.rig.left;
  stereo.rig.T_left_right = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(baseline, 0, 0));
  stereo.rectified = true;
  return stereo;
}

void KittiDataset::findGroundTruth() {
  std::filesystem::path sequence = std::filesystem::absolute(root_).lexically_normal();
  if (sequence.filename().empty()) sequence = sequence.parent_path();
  std::filesystem::path path = root_ / "poses.txt";
  if (!std::filesystem::is_regular_file(path))
    path = sequence.parent_path().parent_path() / "poses" / (sequence.filename().string() + ".txt");
  if (!std::filesystem::is_regular_file(path)) return;
  for (const auto& line : dataset_files::readTextLines(path, "KITTI ground-truth poses")) {
    const auto values = twelveNumbers(splitFields(line.text), 0);
    if (!values) failAt(path, line.number, "expected 12 values (3x4 row-major camera-to-world pose)");
    if (ground_truth_.size() == stamps_.size())
      failAt(path, line.number,
             "more poses than the " + std::to_string(stamps_.size()) + " frames of times.txt");
    Eigen::Matrix3d rotation;
    Eigen::Vector3d translation;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        rotation(r, c) = (*values)[r * 4 + c];
      translation(r) = (*values)[r * 4 + 3];
    }
    ground_truth_.push_back({stamps_[ground_truth_.size()], SE3(rotation, translation)});
  }
  if (ground_truth_.size() != stamps_.size())
    throw DatasetError(path.string() + ": " + std::to_string(ground_truth_.size()) + " poses for " +
                       std::to_string(stamps_.size()) +
                       " frames of times.txt (KITTI has one pose per frame)");
}

std::filesystem::path KittiDataset::imagePath(const std::string& camera_dir, std::size_t index) const {
  std::ostringstream name;
  name << std::setw(6) << std::setfill('0') << index << ".png";
  return root_ / camera_dir / name.str();
}

SensorFrame KittiDataset::load(std::size_t index) const {
  StereoFrame frame;
  frame.stamp = stamps_.at(index);
  frame.sequence = index;
  const std::filesystem::path left = imagePath("image_0", index);
  const std::filesystem::path right = imagePath("image_1", index);
  frame.left = dataset_files::readImage(left, cv::IMREAD_GRAYSCALE);
  frame.right = dataset_files::readImage(right, cv::IMREAD_GRAYSCALE);
  dataset_files::requireCalibratedSize(frame.left, stereo().rig.left, left);
  dataset_files::requireCalibratedSize(frame.right, stereo().rig.right, right);
  return frame;
}

}  // namespace modslam
