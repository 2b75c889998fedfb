// modslam_eval: ATE and RPE of an estimated TUM trajectory against ground truth, with the TUM benchmark's
// definitions (services/evaluation/trajectory_evaluation.hpp), as a readable table and optionally JSON/CSV.
#include <exception>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/geometry/trajectory.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"

namespace {

void printTable(const modslam::TrajectoryEvaluation& e, const std::string& gt_path,
                const std::string& est_path) {
  const auto& o = e.options;
  std::cout << std::fixed;
  std::cout << "ground truth    " << gt_path << "\n"
            << "estimate        " << est_path << "\n"
            << "matched poses   " << e.matched_poses << " (of gt " << e.gt_poses << ", est " << e.est_poses
            << "; max dt " << std::setprecision(3) << o.max_time_difference << " s)\n";
  if (o.fixed_alignment)
    std::cout << "alignment       fixed (--align-with: another estimate's alignment to the ground truth)\n";
  else if (o.align_sim3)
    std::cout << "alignment       Sim(3), scale " << std::setprecision(6) << e.alignment.scale << "\n";
  else
    std::cout << "alignment       SE(3) (rotation + translation, no scale)\n";

  const auto metres = [](const char* label, double value) {
    std::cout << label << std::setprecision(6) << std::setw(12) << value << " m  (" << std::setprecision(2)
              << std::setw(8) << value * 100.0 << " cm)\n";
  };
  std::cout << "ATE over " << e.ate_m.count << " pairs\n";
  metres("  rmse        ", e.ate_m.rmse);
  metres("  mean        ", e.ate_m.mean);
  metres("  median      ", e.ate_m.median);
  metres("  max         ", e.ate_m.max);

  std::cout << "RPE over " << std::setprecision(3) << o.rpe_delta_seconds << " s, "
            << e.rpe_translation_m.count << " pairs\n";
  if (e.rpe_translation_m.count == 0) {
    std::cout << "  n/a (no pair of estimated poses spans the delta with ground truth at both ends)\n";
    return;
  }
  metres("  trans rmse  ", e.rpe_translation_m.rmse);
  std::cout << "  rot rmse    " << std::setprecision(6) << std::setw(12) << e.rpe_rotation_deg.rmse
            << " deg\n";
}

void writeErrorsCsv(const modslam::TrajectoryEvaluation& e, const std::string& path) {
  std::ofstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot write errors CSV");
  // Stamps with the 6 decimals of TUM files; more would only print the binary representation error.
  file << "gt_stamp,est_stamp,ate_m,gt_x,gt_y,gt_z,est_aligned_x,est_aligned_y,est_aligned_z\n" << std::fixed;
  for (const auto& a : e.ate_errors) {
    file << std::setprecision(6) << a.gt_stamp << ',' << a.est_stamp << std::setprecision(9) << ','
         << a.error_m;
    for (int k = 0; k < 3; ++k)
      file << ',' << a.gt_position[k];
    for (int k = 0; k < 3; ++k)
      file << ',' << a.est_position_aligned[k];
    file << '\n';
  }
  if (!file) throw std::runtime_error(path + ": error while writing errors CSV");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ATE and RPE of an estimated trajectory against ground truth (TUM benchmark definitions)"};
  std::string gt_path;
  std::string est_path;
  std::string json_path;
  std::string csv_path;
  modslam::EvaluationOptions options;
  app.add_option("--gt", gt_path, "ground-truth trajectory, TUM format")->required();
  app.add_option("--est", est_path, "estimated trajectory, TUM format")->required();
  app.add_option("--json", json_path, "write the summary figures as JSON to this file");
  app.add_option("--max-dt", options.max_time_difference, "maximum stamp difference for a match, seconds")
      ->capture_default_str();
  app.add_option("--delta", options.rpe_delta_seconds, "RPE interval, seconds")->capture_default_str();
  app.add_flag("--sim3", options.align_sim3, "align with scale (monocular estimates)");
  app.add_option("--errors-csv", csv_path, "write the per-pair ATE errors as CSV to this file");
  std::string align_with_path;
  double from_stamp = -std::numeric_limits<double>::infinity();
  app.add_option(
      "--align-with", align_with_path,
      "evaluate in the alignment this other estimate (e.g. the session that made a map) has to the "
      "ground truth, instead of fitting one: a session in a loaded map is measured in the map's "
      "frame");
  app.add_option("--from-stamp", from_stamp, "evaluate only the estimated poses stamped at or after this");
  CLI11_PARSE(app, argc, argv);

  try {
    const modslam::Trajectory gt = modslam::readTumTrajectory(gt_path);
    modslam::Trajectory est = modslam::readTumTrajectory(est_path);
    std::erase_if(est, [&](const modslam::StampedPose& pose) { return pose.stamp < from_stamp; });
    if (!align_with_path.empty())
      options.fixed_alignment =
          modslam::alignmentOf(gt, modslam::readTumTrajectory(align_with_path), options);
    const modslam::TrajectoryEvaluation evaluation = modslam::evaluateTrajectory(gt, est, options);
    printTable(evaluation, gt_path, est_path);
    if (!json_path.empty()) {
      std::ofstream file(json_path);
      file << modslam::toJson(evaluation).dump(2) << '\n';
      if (!file) throw std::runtime_error(json_path + ": cannot write JSON");
    }
    if (!csv_path.empty()) writeErrorsCsv(evaluation, csv_path);
  } catch (const std::exception& error) {
    std::cerr << "modslam_eval: " << error.what() << '\n';
    return 1;
  }
  return 0;
}
