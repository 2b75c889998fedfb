#include "services/synthetic/synthetic_trajectory.hpp"

#include <cmath>
#include <stdexcept>

namespace modslam::synthetic {

namespace {

constexpr double kPi = 3.14159265358979323846;

double degrees(double value) {
  return value * kPi / 180.0;
}

// Camera pose at `position` with heading `yaw` about world z (0 = looking along +x), `pitch` up from the
// horizontal and `roll` about the optical axis; the camera's y axis points down when pitch and roll are zero.
SE3 cameraPose(const Eigen::Vector3d& position, double yaw, double pitch, double roll) {
  const Eigen::Vector3d forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                std::sin(pitch));
  const Eigen::Vector3d level_right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d level_down = forward.cross(level_right);
  Eigen::Matrix3d rotation;
  rotation.col(0) = std::cos(roll) * level_right + std::sin(roll) * level_down;
  rotation.col(1) = -std::sin(roll) * level_right + std::cos(roll) * level_down;
  rotation.col(2) = forward;
  return SE3(rotation, position);
}

// s runs from 0 to 1 over the sequence. The ellipse stays 1.3 m or more from every object; the heading turns
// with the polar angle (not the ellipse normal) so that the turn rate is uniform, and every term is periodic
// so the last pose is exactly the first.
SE3 loopPose(double s) {
  const double a = 2.0 * kPi * s;
  const Eigen::Vector3d position(1.5 * std::cos(a), 1.1 * std::sin(a), 1.35 + 0.12 * std::sin(2.0 * a));
  return cameraPose(position, a + degrees(20.0), degrees(-3.0 + 4.0 * std::sin(3.0 * a)),
                    degrees(1.5 * std::sin(2.0 * a + 0.5)));
}

// Eased so that the camera starts and stops at rest, and monotonic so no place is seen from the same spot
// twice. It looks towards the -y wall, turned towards the direction of travel.
SE3 linePose(double s) {
  const double eased = 0.5 * (1.0 - std::cos(kPi * s));
  const Eigen::Vector3d position(-2.1 + 4.1 * eased, -0.2, 1.3 + 0.1 * std::sin(kPi * s));
  return cameraPose(position, degrees(-65.0), degrees(-5.0 + 2.0 * std::sin(2.0 * kPi * s)),
                    degrees(1.0 * std::sin(3.0 * kPi * s)));
}

// Gerono lemniscate x = (A/2) sin 2a, y = B sin a with its lobes along the room's short side, so that the
// views across the room on the way back to the centre stay within about 4 m. The heading follows the
// velocity (A cos 2a, B cos a), which never vanishes.
SE3 figure8Pose(double s) {
  const double a = 2.0 * kPi * s;
  const Eigen::Vector3d position(0.5 * std::sin(2.0 * a), 1.3 * std::sin(a), 1.4 + 0.1 * std::sin(a));
  const double yaw = std::atan2(1.3 * std::cos(a), std::cos(2.0 * a));
  return cameraPose(position, yaw, degrees(-2.0 + 3.0 * std::sin(2.0 * a)), degrees(2.0 * std::sin(a)));
}

struct Sinusoid {
  double amplitude, frequency_hz, phase;
  double at(double t) const { return amplitude * std::sin(2.0 * kPi * frequency_hz * t + phase); }
};

double sumOf(const Sinusoid (&terms)[2], double t) {
  return terms[0].at(t) + terms[1].at(t);
}

// Incommensurate frequencies so the motion does not visibly repeat; amplitudes of 1-3 cm and 1-3 degrees.
SE3 shakePose(double t) {
  static constexpr Sinusoid kX[2] = {{0.025, 0.31, 0.0}, {0.008, 1.37, 1.1}};
  static constexpr Sinusoid kY[2] = {{0.020, 0.43, 2.0}, {0.007, 1.71, 0.3}};
  static constexpr Sinusoid kZ[2] = {{0.015, 0.37, 4.1}, {0.006, 1.53, 2.7}};
  static constexpr Sinusoid kYaw[2] = {{2.5, 0.23, 0.7}, {0.8, 1.13, 3.0}};
  static constexpr Sinusoid kPitch[2] = {{2.0, 0.29, 1.9}, {0.7, 1.27, 0.4}};
  static constexpr Sinusoid kRoll[2] = {{1.5, 0.19, 5.0}, {0.5, 0.97, 2.2}};
  const Eigen::Vector3d position(1.2 + sumOf(kX, t), 0.0 + sumOf(kY, t), 1.4 + sumOf(kZ, t));
  return cameraPose(position, degrees(10.0 + sumOf(kYaw, t)), degrees(-3.0 + sumOf(kPitch, t)),
                    degrees(sumOf(kRoll, t)));
}

}  // namespace

TrajectoryKind parseTrajectoryKind(const std::string& name) {
  if (name == "loop") return TrajectoryKind::kLoop;
  if (name == "line") return TrajectoryKind::kLine;
  if (name == "figure8") return TrajectoryKind::kFigure8;
  if (name == "shake") return TrajectoryKind::kShake;
  throw std::invalid_argument("unknown trajectory '" + name + "' (expected loop, line, figure8 or shake)");
}

std::string trajectoryKindName(TrajectoryKind kind) {
  switch (kind) {
    case TrajectoryKind::kLoop:
      return "loop";
    case TrajectoryKind::kLine:
      return "line";
    case TrajectoryKind::kFigure8:
      return "figure8";
    case TrajectoryKind::kShake:
      return "shake";
  }
  throw std::invalid_argument("invalid trajectory kind");
}

Trajectory makeSyntheticTrajectory(TrajectoryKind kind, int frames, double fps, int laps,
                                   double dwell_seconds) {
  if (frames < 2) throw std::invalid_argument("a synthetic trajectory needs at least 2 frames");
  if (laps < 1) throw std::invalid_argument("a synthetic trajectory needs at least one lap");
  if (laps > 1 && kind != TrajectoryKind::kLoop && kind != TrajectoryKind::kFigure8)
    throw std::invalid_argument("only the closed paths (loop, figure8) can be flown more than once");
  if (!(fps > 0) || !std::isfinite(fps)) throw std::invalid_argument("frame rate must be positive");
  const double lap_seconds = (frames - 1) / fps / laps;
  const double dwell = dwell_seconds / lap_seconds;  // the fraction of each lap held still
  if (!(dwell >= 0) || !(dwell < 0.5))
    throw std::invalid_argument("the dwell must be >= 0 s and under half a lap (" +
                                std::to_string(lap_seconds / 2) + " s)");
  if (dwell > 0 && kind != TrajectoryKind::kLoop && kind != TrajectoryKind::kFigure8)
    throw std::invalid_argument("only the closed paths (loop, figure8) can dwell at their start");
  Trajectory trajectory;
  trajectory.reserve(frames);
  for (int i = 0; i < frames; ++i) {
    const double stamp = i / fps;
    // The lap's parameter in [0, 1]; a closed path's pose at 1 is its pose at 0, so laps join seamlessly.
    const double laps_done = static_cast<double>(i) * laps / (frames - 1);
    const double lap_fraction = i == frames - 1 ? 1.0 : laps_done - std::floor(laps_done);
    const double s = lap_fraction < dwell ? 0.0 : (lap_fraction - dwell) / (1 - dwell);
    SE3 pose;
    switch (kind) {
      case TrajectoryKind::kLoop:
        pose = loopPose(s);
        break;
      case TrajectoryKind::kLine:
        pose = linePose(s);
        break;
      case TrajectoryKind::kFigure8:
        pose = figure8Pose(s);
        break;
      case TrajectoryKind::kShake:
        pose = shakePose(stamp);
        break;
    }
    trajectory.push_back({stamp, pose});
  }
  return trajectory;
}

}  // namespace modslam::synthetic
