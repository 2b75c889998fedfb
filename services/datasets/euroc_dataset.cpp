#include "services/datasets/euroc_dataset.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "services/datasets/dataset_files.hpp"

namespace modslam {

namespace {

using dataset_files::failAt;
using dataset_files::parseDouble;
using dataset_files::parseUnsigned;
using dataset_files::splitFields;

struct StampedImage {
  std::uint64_t stamp_ns = 0;
  std::filesystem::path file;
};

std::vector<StampedImage> readCameraCsv(const std::filesystem::path& camera_dir) {
  const std::filesystem::path path = camera_dir / "data.csv";
  std::vector<StampedImage> images;
  for (const auto& line : dataset_files::readTextLines(path, "EuRoC camera image list")) {
    const auto fields = splitFields(line.text);
    const auto stamp = fields.size() == 2 ? parseUnsigned(fields[0]) : std::nullopt;
    if (!stamp) failAt(path, line.number, "expected 'timestamp [ns],filename'");
    dataset_files::requireIncreasing(images.empty() ? nullptr : &images.back().stamp_ns, *stamp, path,
                                     line.number);
    images.push_back({*stamp, camera_dir / "data" / fields[1]});
  }
  return images;
}

YAML::Node loadSensorYaml(const std::filesystem::path& path) {
  dataset_files::requireFile(path, "EuRoC sensor description");
  std::ifstream file(path);
  std::stringstream buffer;
  buffer << file.rdbuf();
  std::string text = buffer.str();
  // OpenCV's "%YAML:1.0" first line is not a valid YAML directive (it lacks the space): libyaml-based parsers
  // reject it and yaml-cpp 0.7 merely skips it as unknown. Blank it rather than depend on that, keeping the
  // newline so that the line numbers in our messages still match the file.
  if (text.rfind("%YAML", 0) == 0) text.erase(0, text.find('\n'));
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw DatasetError(path.string() + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw DatasetError(path.string() + ": expected a map of sensor keys");
  return root;
}

std::vector<double> numbers(const YAML::Node& map, const std::string& key, std::size_t count,
                            const std::filesystem::path& path) {
  const YAML::Node value = map[key];
  if (!value) throw DatasetError(path.string() + ": missing key '" + key + "'");
  std::vector<double> result;
  try {
    result = value.as<std::vector<double>>();
  } catch (const YAML::Exception&) {
    // Not a list of numbers: left empty, so reported below with the line.
  }
  if (result.size() != count)
    failAt(path, value.Mark().line + 1, "key '" + key + "' must list " + std::to_string(count) + " numbers");
  return result;
}

double number(const YAML::Node& map, const std::string& key, const std::filesystem::path& path) {
  const YAML::Node value = map[key];
  if (!value) throw DatasetError(path.string() + ": missing key '" + key + "'");
  try {
    return value.as<double>();
  } catch (const YAML::Exception&) {
    failAt(path, value.Mark().line + 1, "key '" + key + "' must be a number");
  }
}

void requireValue(const YAML::Node& map, const std::string& key, const std::string& expected,
                  const std::filesystem::path& path) {
  const YAML::Node value = map[key];
  if (value && (!value.IsScalar() || value.Scalar() != expected))
    failAt(path, value.Mark().line + 1,
           "key '" + key + "' must be '" + expected + "' (the only model supported)");
}

SE3 readTransform(const YAML::Node& root, const std::string& key, const std::filesystem::path& path) {
  const YAML::Node node = root[key];
  if (!node || !node.IsMap())
    throw DatasetError(path.string() + ": missing map '" + key + "' {cols, rows, data}");
  if (number(node, "rows", path) != 4 || number(node, "cols", path) != 4)
    failAt(path, node.Mark().line + 1, "key '" + key + "' must be a 4x4 matrix");
  const auto data = numbers(node, "data", 16, path);
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i)
    m(i / 4, i % 4) = data[i];
  return SE3::fromMatrix(m);
}

}  // namespace

EurocCamera readEurocCameraSensor(const std::filesystem::path& sensor_yaml) {
  const YAML::Node root = loadSensorYaml(sensor_yaml);
  requireValue(root, "camera_model", "pinhole", sensor_yaml);
  requireValue(root, "distortion_model", "radial-tangential", sensor_yaml);
  const auto resolution = numbers(root, "resolution", 2, sensor_yaml);
  const auto k = numbers(root, "intrinsics", 4, sensor_yaml);
  const auto d = numbers(root, "distortion_coefficients", 4, sensor_yaml);
  if (resolution[0] != std::floor(resolution[0]) || resolution[1] != std::floor(resolution[1]))
    failAt(sensor_yaml, root["resolution"].Mark().line + 1,
           "key 'resolution' must be whole pixels [width, height]");
  RadTanDistortion distortion;
  distortion.k1 = d[0];
  distortion.k2 = d[1];
  distortion.p1 = d[2];
  distortion.p2 = d[3];
  try {
    return EurocCamera{PinholeCamera(static_cast<int>(resolution[0]), static_cast<int>(resolution[1]), k[0],
                                     k[1], k[2], k[3], distortion),
                       readTransform(root, "T_BS", sensor_yaml)};
  } catch (const std::invalid_argument& e) {
    throw DatasetError(sensor_yaml.string() + ": " + e.what());
  }
}

Trajectory readEurocGroundTruth(const std::filesystem::path& csv, const SE3& T_body_camera) {
  Trajectory trajectory;
  std::optional<std::uint64_t> previous;
  for (const auto& line : dataset_files::readTextLines(csv, "EuRoC ground truth")) {
    const auto fields = splitFields(line.text);
    const auto stamp = fields.size() >= 8 ? parseUnsigned(fields[0]) : std::nullopt;
    std::array<double, 7> v{};
    bool ok = stamp.has_value();
    for (std::size_t i = 0; ok && i < v.size(); ++i) {
      const auto value = parseDouble(fields[i + 1]);
      ok = value.has_value();
      if (ok) v[i] = *value;
    }
    if (!ok) failAt(csv, line.number, "expected 'timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z, ...'");
    dataset_files::requireIncreasing(previous ? &*previous : nullptr, *stamp, csv, line.number);
    previous = *stamp;
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-6)) failAt(csv, line.number, "zero quaternion");
    const SE3 T_world_body(q, Eigen::Vector3d(v[0], v[1], v[2]));
    trajectory.push_back({dataset_files::nanosecondsToSeconds(*stamp), T_world_body * T_body_camera});
  }
  return trajectory;
}

EurocDataset::EurocDataset(std::filesystem::path root, const std::filesystem::path& calibration_override)
    : root_(std::move(root)) {
  pairCameras();
  calibration_ = findCalibration(calibration_override);
  findGroundTruth();
}

void EurocDataset::pairCameras() {
  const auto left = readCameraCsv(root_ / "mav0" / "cam0");
  const auto right = readCameraCsv(root_ / "mav0" / "cam1");
  std::size_t l = 0, r = 0;
  while (l < left.size() && r < right.size()) {
    if (left[l].stamp_ns == right[r].stamp_ns) {
      frames_.push_back({left[l].stamp_ns, left[l].file, right[r].file});
      ++l;
      ++r;
    } else if (left[l].stamp_ns < right[r].stamp_ns) {
      ++l;
    } else {
      ++r;
    }
  }
  unpaired_images_ = left.size() + right.size() - 2 * frames_.size();
  if (frames_.empty())
    throw DatasetError(root_.string() + ": no cam0/cam1 images share a timestamp (mav0/cam{0,1}/data.csv)");
}

CameraCalibration EurocDataset::findCalibration(const std::filesystem::path& calibration_override) const {
  const std::filesystem::path yaml = root_ / "calibration.yaml";
  const std::filesystem::path& source = calibration_override.empty() ? yaml : calibration_override;
  if (!calibration_override.empty() || std::filesystem::is_regular_file(yaml)) {
    CameraCalibration calibration = dataset_files::loadCalibrationFile(source);
    if (!std::holds_alternative<StereoCalibration>(calibration))
      throw DatasetError(source.string() + ": an RGB-D calibration, but " + root_.string() +
                         " is a stereo (EuRoC layout) sequence");
    return calibration;
  }
  const EurocCamera left = readEurocCameraSensor(root_ / "mav0" / "cam0" / "sensor.yaml");
  const EurocCamera right = readEurocCameraSensor(root_ / "mav0" / "cam1" / "sensor.yaml");
  StereoCalibration stereo;
  stereo.rig.left = left.camera;
  stereo.rig.right = right.camera;
  stereo.rig.T_left_right = left.T_body_camera.inverse() * right.T_body_camera;
  stereo.rectified = false;
  return stereo;
}

void EurocDataset::findGroundTruth() {
  const std::filesystem::path tum = root_ / "groundtruth_cam0_tum.txt";
  const std::filesystem::path csv = root_ / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  if (std::filesystem::is_regular_file(tum)) {
    ground_truth_ = dataset_files::loadTumGroundTruth(tum);
  } else if (std::filesystem::is_regular_file(csv)) {
    ground_truth_ = readEurocGroundTruth(
        csv, readEurocCameraSensor(root_ / "mav0" / "cam0" / "sensor.yaml").T_body_camera);
  }
}

double EurocDataset::stamp(std::size_t index) const {
  return dataset_files::nanosecondsToSeconds(frames_.at(index).stamp_ns);
}

SensorFrame EurocDataset::load(std::size_t index) const {
  const FrameFiles& files = frames_.at(index);
  StereoFrame frame;
  frame.stamp = dataset_files::nanosecondsToSeconds(files.stamp_ns);
  frame.sequence = index;
  frame.left = dataset_files::readImage(files.left, cv::IMREAD_GRAYSCALE);
  frame.right = dataset_files::readImage(files.right, cv::IMREAD_GRAYSCALE);
  dataset_files::requireCalibratedSize(frame.left, stereo().rig.left, files.left);
  dataset_files::requireCalibratedSize(frame.right, stereo().rig.right, files.right);
  return frame;
}

}  // namespace modslam
