#include <string>

#include <gtest/gtest.h>

#include "services/datasets/dataset.hpp"
#include "tests/services/dataset_test_support.hpp"

namespace modslam {
namespace {

using dataset_test::contains;
using dataset_test::datasetError;
using dataset_test::TempDirectory;
using dataset_test::writeText;

TEST(DatasetOpen, MissingDirectoryIsAnError) {
  TempDirectory dir;
  const auto missing = dir.path() / "no-such-sequence";
  const std::string message = datasetError([&] { openDataset(missing); });
  EXPECT_TRUE(contains(message, missing.string())) << message;
  EXPECT_TRUE(contains(message, "not found")) << message;
}

TEST(DatasetOpen, UnknownLayoutListsWhatWasLookedFor) {
  TempDirectory dir;
  writeText(dir.path() / "depth.txt", "1.0 depth/1.png\n");
  const std::string message = datasetError([&] { openDataset(dir.path()); });
  for (const char* part : {"mav0/", "times.txt", "image_0/", "rgb.txt", "associations.txt"})
    EXPECT_TRUE(contains(message, part)) << message;
}

TEST(DatasetOpen, MissingCalibrationOverrideIsAnError) {
  TempDirectory dir;
  writeText(dir.path() / "rgb.txt", "1.0 rgb/1.png\n");
  writeText(dir.path() / "depth.txt", "1.0 depth/1.png\n");
  const auto override_path = dir.path() / "no-such-calibration.yaml";
  const std::string message = datasetError([&] { openDataset(dir.path(), override_path); });
  EXPECT_TRUE(contains(message, override_path.string())) << message;
}

}  // namespace
}  // namespace modslam
