#include "core/geometry/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace modslam {

Trajectory readTumTrajectory(const std::filesystem::path& path) {
  std::ifstream file(path);
  if (!file) throw TrajectoryFileError(path.string() + ": cannot open trajectory file");
  Trajectory trajectory;
  std::string line;
  int line_number = 0;
  while (std::getline(file, line)) {
    ++line_number;
    std::replace(line.begin(), line.end(), ',', ' ');
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    double stamp;
    std::array<double, 7> v;
    bool ok = static_cast<bool>(fields >> stamp);
    for (double& x : v)
      ok = ok && static_cast<bool>(fields >> x);
    if (!ok)
      throw TrajectoryFileError(path.string() + ":" + std::to_string(line_number) +
                                ": expected 'timestamp tx ty tz qx qy qz qw'");
    const double qnorm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (!std::isfinite(qnorm) || qnorm < 1e-6 || !std::isfinite(stamp))
      throw TrajectoryFileError(path.string() + ":" + std::to_string(line_number) +
                                ": invalid stamp or quaternion");
    trajectory.push_back({stamp, SE3::fromTum(v)});
  }
  return trajectory;
}

void writeTumTrajectory(const Trajectory& trajectory, const std::filesystem::path& path) {
  std::ofstream file(path);
  if (!file) throw TrajectoryFileError(path.string() + ": cannot write trajectory file");
  file << "# timestamp tx ty tz qx qy qz qw\n" << std::fixed;
  for (const auto& p : trajectory) {
    const auto v = p.T_world_camera.toTum();
    file << std::setprecision(6) << p.stamp << std::setprecision(9);
    for (double x : v)
      file << ' ' << x;
    file << '\n';
  }
}

double pathLength(const Trajectory& trajectory) {
  double length = 0;
  for (std::size_t i = 1; i < trajectory.size(); ++i)
    length +=
        (trajectory[i].T_world_camera.translation() - trajectory[i - 1].T_world_camera.translation()).norm();
  return length;
}

}  // namespace modslam
