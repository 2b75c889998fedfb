// The row of a benchmark report's side-by-side comparison (report.json's comparison.rows) for one figure,
// for the tests of the report and of modslam_bench.
#pragma once

#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace modslam::testing {

// The row whose "figure" is `figure`; a test failure and an empty JSON value when there is none.
inline const nlohmann::json& comparisonRow(const nlohmann::json& report, const std::string& figure) {
  for (const auto& row : report["comparison"]["rows"])
    if (row["figure"] == figure) return row;
  ADD_FAILURE() << "no comparison row " << figure;
  static const nlohmann::json missing;
  return missing;
}

}  // namespace modslam::testing
