#include "services/datasets/tum_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>
#include <utility>

#include <Eigen/Core>
#include <opencv2/imgcodecs.hpp>

#include "services/datasets/dataset_files.hpp"

namespace modslam {

namespace {

using dataset_files::failAt;
using dataset_files::parseDouble;
using dataset_files::splitFields;

struct StampedFile {
  double stamp = 0;
  std::filesystem::path file;
};

std::vector<StampedFile> readStampedList(const std::filesystem::path& root, const std::string& name,
                                         const std::string& what) {
  const std::filesystem::path path = root / name;
  std::vector<StampedFile> list;
  for (const auto& line : dataset_files::readTextLines(path, what)) {
    const auto fields = splitFields(line.text);
    const auto stamp = fields.size() == 2 ? parseDouble(fields[0]) : std::nullopt;
    if (!stamp) failAt(path, line.number, "expected 'timestamp path'");
    dataset_files::requireIncreasing(list.empty() ? nullptr : &list.back().stamp, *stamp, path, line.number);
    list.push_back({*stamp, root / fields[1]});
  }
  return list;
}

// 7-Scenes ships only the 3x3 intrinsic matrix; the image size comes from the first colour image and its
// depth PNGs hold millimetres.
RgbdCamera readSevenScenesIntrinsics(const std::filesystem::path& path, const std::filesystem::path& color) {
  const auto lines = dataset_files::readTextLines(path, "7-Scenes intrinsic matrix");
  if (lines.size() != 3)
    throw DatasetError(path.string() + ": expected the 3 rows of a 3x3 intrinsic matrix");
  Eigen::Matrix3d k;
  for (int row = 0; row < 3; ++row) {
    const auto fields = splitFields(lines[row].text);
    if (fields.size() != 3) failAt(path, lines[row].number, "expected 3 numbers (one row of K)");
    for (int col = 0; col < 3; ++col) {
      const auto value = parseDouble(fields[col]);
      if (!value) failAt(path, lines[row].number, "'" + fields[col] + "' is not a number");
      k(row, col) = *value;
    }
  }
  if (k(0, 1) != 0 || k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || k(2, 2) != 1)
    throw DatasetError(path.string() + ": not a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  const cv::Mat image = dataset_files::readImage(color, cv::IMREAD_COLOR);
  try {
    return RgbdCamera{PinholeCamera(image.cols, image.rows, k(0, 0), k(1, 1), k(0, 2), k(1, 2)), 1000.0};
  } catch (const std::invalid_argument& e) {
    throw DatasetError(path.string() + ": " + e.what());
  }
}

}  // namespace

TumDataset::TumDataset(std::filesystem::path root, const std::filesystem::path& calibration_override)
    : root_(std::move(root)) {
  const std::filesystem::path associations = root_ / "associations.txt";
  if (std::filesystem::is_regular_file(associations))
    readAssociations(associations);
  else
    associateByStamp();
  calibration_ = findCalibration(calibration_override);
  const std::filesystem::path ground_truth = root_ / "groundtruth.txt";
  if (std::filesystem::is_regular_file(ground_truth))
    ground_truth_ = dataset_files::loadTumGroundTruth(ground_truth);
}

void TumDataset::readAssociations(const std::filesystem::path& path) {
  for (const auto& line : dataset_files::readTextLines(path, "TUM colour/depth associations")) {
    const auto fields = splitFields(line.text);
    const auto color_stamp = fields.size() == 4 ? parseDouble(fields[0]) : std::nullopt;
    const auto depth_stamp = fields.size() == 4 ? parseDouble(fields[2]) : std::nullopt;
    if (!color_stamp || !depth_stamp)
      failAt(path, line.number, "expected 'rgb_timestamp rgb_path depth_timestamp depth_path'");
    dataset_files::requireIncreasing(frames_.empty() ? nullptr : &frames_.back().stamp, *color_stamp, path,
                                     line.number);
    frames_.push_back({*color_stamp, root_ / fields[1], root_ / fields[3]});
  }
  if (frames_.empty()) throw DatasetError(path.string() + ": lists no frames");
}

// associate.py: every colour/depth pair closer than the gap is a candidate; candidates are accepted closest
// first, each image used at most once, and the result is put back into colour order.
void TumDataset::associateByStamp() {
  const auto color = readStampedList(root_, "rgb.txt", "TUM colour image list");
  const auto depth = readStampedList(root_, "depth.txt", "TUM depth image list");
  struct Candidate {
    double gap;
    std::size_t color, depth;
  };
  std::vector<Candidate> candidates;
  for (std::size_t c = 0; c < color.size(); ++c) {
    const double stamp = color[c].stamp;
    auto it = std::lower_bound(depth.begin(), depth.end(), stamp - kMaxAssociationGap,
                               [](const StampedFile& d, double s) { return d.stamp < s; });
    for (; it != depth.end() && it->stamp < stamp + kMaxAssociationGap; ++it) {
      const double gap = std::abs(it->stamp - stamp);
      if (gap < kMaxAssociationGap)
        candidates.push_back({gap, c, static_cast<std::size_t>(it - depth.begin())});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.gap, a.color, a.depth) < std::tie(b.gap, b.color, b.depth);
  });
  std::vector<bool> color_used(color.size(), false), depth_used(depth.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const auto& candidate : candidates) {
    if (color_used[candidate.color] || depth_used[candidate.depth]) continue;
    color_used[candidate.color] = depth_used[candidate.depth] = true;
    pairs.emplace_back(candidate.color, candidate.depth);
  }
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [c, d] : pairs)
    frames_.push_back({color[c].stamp, color[c].file, depth[d].file});
  unassociated_color_frames_ = color.size() - pairs.size();
  if (frames_.empty())
    throw DatasetError(root_.string() + ": no image of rgb.txt has one of depth.txt within " +
                       std::to_string(kMaxAssociationGap) + " s (" + std::to_string(color.size()) +
                       " colour, " + std::to_string(depth.size()) + " depth images listed)");
}

CameraCalibration TumDataset::findCalibration(const std::filesystem::path& calibration_override) const {
  const std::filesystem::path yaml = root_ / "calibration.yaml";
  const std::filesystem::path intrinsics = root_ / "camera-intrinsics.txt";
  CameraCalibration calibration;
  std::filesystem::path source;
  if (!calibration_override.empty()) {
    source = calibration_override;
    calibration = dataset_files::loadCalibrationFile(source);
  } else if (std::filesystem::is_regular_file(yaml)) {
    source = yaml;
    calibration = dataset_files::loadCalibrationFile(source);
  } else if (std::filesystem::is_regular_file(intrinsics)) {
    return readSevenScenesIntrinsics(intrinsics, frames_.front().color);
  } else {
    throw DatasetError(
        root_.string() +
        ": no camera calibration (looked for calibration.yaml and 7-Scenes camera-intrinsics.txt); "
        "TUM RGB-D downloads carry none: pass --calibration FILE with a modslam camera config");
  }
  if (!std::holds_alternative<RgbdCamera>(calibration))
    throw DatasetError(source.string() + ": a stereo calibration, but " + root_.string() +
                       " is an RGB-D (TUM layout) sequence");
  return calibration;
}

SensorFrame TumDataset::load(std::size_t index) const {
  const FrameFiles& files = frames_.at(index);
  RgbdFrame frame;
  frame.stamp = files.stamp;
  frame.sequence = index;
  frame.color = dataset_files::readImage(files.color, cv::IMREAD_COLOR);
  frame.depth = dataset_files::readImage(files.depth, cv::IMREAD_UNCHANGED);
  dataset_files::requireCalibratedSize(frame.color, camera().camera, files.color);
  if (frame.depth.type() != CV_16UC1)
    throw DatasetError(files.depth.string() + ": depth must be 16-bit single-channel, not " +
                       cv::typeToString(frame.depth.type()));
  if (frame.depth.size() != frame.color.size())
    throw DatasetError(files.depth.string() + ": depth is " + dataset_files::sizeText(frame.depth.size()) +
                       " but its colour image is " + dataset_files::sizeText(frame.color.size()));
  return frame;
}

}  // namespace modslam
