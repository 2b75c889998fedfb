#include "services/datasets/odometry_file.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>

#include <Eigen/Eigenvalues>

#include "services/datasets/dataset.hpp"
#include "services/datasets/dataset_files.hpp"

namespace modslam {

std::vector<OdometryMeasurement> readOdometryFile(const std::filesystem::path& path) {
  using namespace dataset_files;
  std::vector<OdometryMeasurement> measurements;
  std::optional<double> previous;
  for (const TextLine& line : readTextLines(path, "external odometry")) {
    const std::vector<std::string> fields = splitFields(line.text);
    if (fields.size() != 8 && fields.size() != 8 + 36)
      failAt(path, line.number,
             "expected 8 fields (stamp tx ty tz qx qy qz qw) or 44 (and a 6x6 covariance), got " +
                 std::to_string(fields.size()));
    std::vector<double> values;
    for (const std::string& field : fields) {
      const auto value = parseDouble(field);
      if (!value) failAt(path, line.number, "'" + field + "' is not a finite number");
      values.push_back(*value);
    }
    OdometryMeasurement m;
    m.stamp = values[0];
    if (Eigen::Vector4d(values[4], values[5], values[6], values[7]).norm() < 1e-9)
      failAt(path, line.number, "zero quaternion");
    m.T_odom_camera.pose =
        SE3::fromTum({values[1], values[2], values[3], values[4], values[5], values[6], values[7]});
    if (values.size() == 44) {
      for (int i = 0; i < 36; ++i)
        m.T_odom_camera.covariance(i / 6, i % 6) = values[8 + i];
      const Matrix6d& c = m.T_odom_camera.covariance;
      if ((c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, c.cwiseAbs().maxCoeff()))
        failAt(path, line.number, "the covariance is not symmetric");
      if (Eigen::SelfAdjointEigenSolver<Matrix6d>(c).eigenvalues().minCoeff() < -1e-12)
        failAt(path, line.number, "the covariance is not positive semi-definite");
      m.T_odom_camera.covariance_known = true;
    }
    requireIncreasing(previous ? &*previous : nullptr, m.stamp, path, line.number);
    measurements.push_back(m);
    previous = m.stamp;
  }
  return measurements;
}

void writeOdometryFile(const std::vector<OdometryMeasurement>& measurements,
                       const std::filesystem::path& path) {
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (!file) throw DatasetError(path.string() + ": cannot be written");
  std::fprintf(file, "# stamp tx ty tz qx qy qz qw [6x6 covariance, row-major, tangent [rho, phi]]\n");
  for (const OdometryMeasurement& m : measurements) {
    const auto tum = m.T_odom_camera.pose.toTum();
    std::fprintf(file, "%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f", m.stamp, tum[0], tum[1], tum[2], tum[3],
                 tum[4], tum[5], tum[6]);
    if (m.T_odom_camera.covariance_known)
      for (int i = 0; i < 36; ++i)
        std::fprintf(file, " %.9g", m.T_odom_camera.covariance(i / 6, i % 6));
    std::fprintf(file, "\n");
  }
  if (std::fclose(file) != 0) throw DatasetError(path.string() + ": write failed");
}

}  // namespace modslam
