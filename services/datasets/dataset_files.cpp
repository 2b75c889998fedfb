#include "services/datasets/dataset_files.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "services/datasets/dataset.hpp"

namespace modslam::dataset_files {

std::vector<TextLine> readTextLines(const std::filesystem::path& path, const std::string& what) {
  requireFile(path, what);
  std::ifstream file(path);
  if (!file) throw DatasetError(path.string() + ": cannot open");
  std::vector<TextLine> lines;
  std::string text;
  std::size_t number = 0;
  while (std::getline(file, text)) {
    ++number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const auto first = text.find_first_not_of(" \t");
    if (first == std::string::npos || text[first] == '#') continue;
    lines.push_back({number, std::move(text)});
  }
  return lines;
}

void failAt(const std::filesystem::path& path, std::size_t line, const std::string& message) {
  throw DatasetError(path.string() + ":" + std::to_string(line) + ": " + message);
}

std::vector<std::string> splitFields(std::string_view text) {
  std::vector<std::string> fields;
  constexpr std::string_view separators = " \t,";
  std::size_t begin = text.find_first_not_of(separators);
  while (begin != std::string_view::npos) {
    const std::size_t end = text.find_first_of(separators, begin);
    fields.emplace_back(text.substr(begin, end - begin));
    begin = text.find_first_not_of(separators, end);
  }
  return fields;
}

std::optional<double> parseDouble(std::string_view field) {
  double value = 0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (error != std::errc() || end != field.data() + field.size() || !std::isfinite(value))
    return std::nullopt;
  return value;
}

std::optional<std::uint64_t> parseUnsigned(std::string_view field) {
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (error != std::errc() || end != field.data() + field.size()) return std::nullopt;
  return value;
}

double nanosecondsToSeconds(std::uint64_t nanoseconds) {
  constexpr std::uint64_t kPerSecond = 1'000'000'000;
  return static_cast<double>(nanoseconds / kPerSecond) + static_cast<double>(nanoseconds % kPerSecond) * 1e-9;
}

cv::Mat readImage(const std::filesystem::path& path, int flags) {
  requireFile(path, "image listed by the dataset");
  cv::Mat image;
  // A truncated or corrupt file makes imread return an empty image (libpng or libjpeg print their own
  // complaint to stderr), but a corrupt header claiming an implausible size makes it throw (OpenCV checks the
  // size outside its decoder's try): either way the message names the file.
  try {
    image = cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    throw DatasetError(path.string() + ": cannot decode image: " + e.what());
  }
  if (image.empty()) throw DatasetError(path.string() + ": cannot decode image");
  return image;
}

std::string sizeText(const cv::Size& size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

void requireCalibratedSize(const cv::Mat& image, const PinholeCamera& camera,
                           const std::filesystem::path& path) {
  const cv::Size expected(camera.width(), camera.height());
  if (image.size() != expected)
    throw DatasetError(path.string() + ": image is " + sizeText(image.size()) + " but the calibration says " +
                       sizeText(expected));
}

void requireFile(const std::filesystem::path& path, const std::string& what) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error))
    throw DatasetError(path.string() + ": missing (" + what + ")");
}

CameraCalibration loadCalibrationFile(const std::filesystem::path& path) {
  try {
    return loadCalibration(path);
  } catch (const CalibrationError& e) {
    throw DatasetError(e.what());
  }
}

Trajectory loadTumGroundTruth(const std::filesystem::path& path) {
  Trajectory trajectory;
  try {
    trajectory = readTumTrajectory(path);
  } catch (const TrajectoryFileError& e) {
    throw DatasetError(e.what());
  }
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    if (!(trajectory[i].stamp > trajectory[i - 1].stamp))
      throw DatasetError(path.string() + ": stamps must increase, but pose " + std::to_string(i + 1) +
                         " (stamp " + std::to_string(trajectory[i].stamp) + ") does not follow pose " +
                         std::to_string(i) + " (stamp " + std::to_string(trajectory[i - 1].stamp) + ")");
  }
  return trajectory;
}

}  // namespace modslam::dataset_files
