// ExternalOdometry — role X: passes an external odometry source's pose and covariance through, as RTAB-Map
// does with wheel odometry or a VIO. Registered as "external_odometry" for OdometryComponent.
//
//   input:      OdometryInput: the stamp, the external odometry stream (input.external_odometry: modslam_run
//               --odometry FILE or the dataset's odometry.txt; modslamd's modslam/external_odometry topic),
//               T_calibrated_tracked and the previous location's stamp. The frame, its features, the
//               matcher and the pose optimiser are not used: the features still make the locations.
//   output:     SamplePoseEstimate: T_world_camera = T_odom_camera, the tracked camera's pose in the source's
//               own odometry frame: the calibrated camera's pose at the frame's stamp as OdometryStream::at
//               gives it (interpolated between measurements), composed with T_calibrated_tracked.
//               Covariance: each measurement's is that of its own step (as RTAB-Map's odometry reports each
//               registration's), so the estimate's is the steps' since the previous location added up, each
//               moved to the current camera by the adjoint of the motion from it: the covariance of the
//               odometry link the frame may end. A step without one counts as diag(translation_sigma_m^2 x3,
//               rotation_sigma^2 x3), and covariance_known is then false. Before the first location, or
//               with no whole step since it, the nearest measurement's. Carried over to the tracked camera's
//               right perturbation. inliers = 0. Invalid, with the stream's reason, when no measurement is
//               near the stamp.
//   parameters: max_stamp_gap_s (0.1)      how far from the frame's stamp a measurement may be
//               wait_ms (100)              how long a live frame waits for a measurement at or after its
//                                          stamp (an offline stream is complete: no wait)
//               translation_sigma_m (0.01) a step's covariance when the source gives none
//               rotation_sigma_deg (1)
//   state:      none; threading: any thread.
#pragma once

#include <chrono>

#include "components/odometry/odometry_inputs.hpp"
#include "core/composition/parameters.hpp"

namespace modslam {

class ComponentRegistry;

class ExternalOdometry : public OdometryComponent {
 public:
  struct Options {
    double max_stamp_gap_s = 0.1;
    std::chrono::milliseconds wait{100};
    double translation_sigma_m = 0.01;
    double rotation_sigma_deg = 1.0;
  };

  // Both throw ConfigError naming the offending key.
  explicit ExternalOdometry(const Options& options);
  explicit ExternalOdometry(Parameters& parameters);

  // Throws std::invalid_argument when the input has no external odometry stream (the runner gave none).
  SamplePoseEstimate estimate(const OdometryInput& input) override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
};

}  // namespace modslam
