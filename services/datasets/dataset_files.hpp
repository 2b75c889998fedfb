// File handling the dataset readers share: line-numbered reading of their text index files, strict number
// parsing, image decoding, and translation of the core's calibration and trajectory errors, so that every
// reader reports a problem as a DatasetError naming the file (and, for text files, the line).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"

namespace modslam::dataset_files {

// One meaningful line of a text file with its 1-based number in the file (comments count, so the number is
// what an editor shows).
struct TextLine {
  std::size_t number = 0;
  std::string text;
};

// All lines except blank ones and '#' comments, with '\r' removed. Throws DatasetError if the file is
// missing, saying `what` the file should have been.
std::vector<TextLine> readTextLines(const std::filesystem::path& path, const std::string& what);

// Throws DatasetError "path:line: message".
[[noreturn]] void failAt(const std::filesystem::path& path, std::size_t line, const std::string& message);

// Frames are indexed in file order and associated by stamp, so stamps must increase line by line. `previous`
// is null for the first line.
template <class Stamp>
void requireIncreasing(const Stamp* previous, Stamp stamp, const std::filesystem::path& path,
                       std::size_t line) {
  if (previous && !(stamp > *previous))
    failAt(path, line,
           "stamp " + std::to_string(stamp) + " does not increase over the previous line's " +
               std::to_string(*previous));
}

// Splits at whitespace and commas, the separators of TUM, KITTI and EuRoC (CSV) files.
std::vector<std::string> splitFields(std::string_view text);

// The whole field as a finite number, or nullopt (trailing characters, "nan" and "inf" are rejected).
std::optional<double> parseDouble(std::string_view field);
std::optional<std::uint64_t> parseUnsigned(std::string_view field);

// Sensor stamps in nanoseconds (EuRoC) to seconds, splitting off whole seconds first so that the only
// rounding is the final one to double.
double nanosecondsToSeconds(std::uint64_t nanoseconds);

// cv::imread that throws DatasetError when the file is missing or cannot be decoded.
cv::Mat readImage(const std::filesystem::path& path, int flags);

// "640x480", for messages.
std::string sizeText(const cv::Size& size);

// Throws DatasetError naming `path` unless `image` has the calibrated camera's size.
void requireCalibratedSize(const cv::Mat& image, const PinholeCamera& camera,
                           const std::filesystem::path& path);

// Throws DatasetError "<path>: missing (<what>)" unless `path` is a regular file.
void requireFile(const std::filesystem::path& path, const std::string& what);

// loadCalibration with CalibrationError rethrown as DatasetError.
CameraCalibration loadCalibrationFile(const std::filesystem::path& path);

// readTumTrajectory with TrajectoryFileError rethrown as DatasetError; also rejects stamps that go backwards,
// which would break every later association by stamp.
Trajectory loadTumGroundTruth(const std::filesystem::path& path);

}  // namespace modslam::dataset_files
