// Scratch directories, small fixture files and error-message capture for the dataset reader tests.
#pragma once

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "services/datasets/dataset.hpp"

namespace modslam::dataset_test {

// A fresh directory under the system temp dir, named after the running test, removed with everything in it.
class TempDirectory {
 public:
  TempDirectory() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string test = info ? std::string(info->test_suite_name()) + "-" + info->name() : "test";
    path_ = std::filesystem::temp_directory_path() /
            ("modslam-" + test + "-" + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(path_);
  }
  ~TempDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDirectory(const TempDirectory&) = delete;
  TempDirectory& operator=(const TempDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void writeText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream file(path);
  file << text;
  ASSERT_TRUE(file.good()) << "cannot write " << path;
}

inline void writeImage(const std::filesystem::path& path, const cv::Mat& image) {
  std::filesystem::create_directories(path.parent_path());
  ASSERT_TRUE(cv::imwrite(path.string(), image)) << "cannot write " << path;
}

// The message of the DatasetError `action` throws; records a failure when it throws none.
template <class Action>
std::string datasetError(Action&& action) {
  try {
    action();
  } catch (const DatasetError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a DatasetError";
  return {};
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Where the shared real data sets live (MODSLAM_SHARED_DATA_DIR, set by tests/CMakeLists.txt).
inline std::filesystem::path sharedDataSet(const std::string& name) {
  return std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / name;
}

}  // namespace modslam::dataset_test
