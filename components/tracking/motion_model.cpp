#include "components/tracking/motion_model.hpp"

namespace modslam {

MotionModel::MotionModel(Parameters& p)
    : MotionModel(p.get<double>(
          "max_gap_s", 1.0, [](const double& v) { return v > 0; }, "positive")) {}

SamplePoseEstimate MotionModel::estimate(const MotionPredictionInput& in) {
  SamplePoseEstimate out;
  if (!in.previous) {
    out.failure_reason = "no previous pose";
    return out;
  }
  const double gap = in.stamp - in.previous->stamp;
  if (gap > max_gap_s_ || gap < 0) {
    out.failure_reason = "gap of " + std::to_string(gap) + " s since the last pose";
    return out;
  }
  // One pose says nothing about the motion: a zero-velocity guess after a 1 m step (a car at 10 Hz) lets the
  // projection search match the image centre, where points barely move, and settle on a wrong pose.
  const double last_step = in.before_previous ? in.previous->stamp - in.before_previous->stamp : 0.0;
  if (!(last_step > 0)) {
    out.failure_reason = "no velocity yet (one previous pose)";
    return out;
  }
  out.valid = true;
  // Motion in the previous camera frame, scaled on the Lie algebra to the current time step.
  const SE3 step = in.before_previous->T_world_camera.inverse() * in.previous->T_world_camera;
  out.T_world_camera.pose = in.previous->T_world_camera * SE3::exp(step.log() * (gap / last_step));
  return out;
}

void MotionModel::registerWith(ComponentRegistry& registry) {
  registry.add<XComponent<MotionPredictionInput>, MotionModel>(
      "constant_velocity", "X: constant-velocity prediction from the two previous poses");
}

}  // namespace modslam
