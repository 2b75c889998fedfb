// The whitened reprojection residual shared by pose-only optimisation and bundle adjustment: the pixel
// (u, v) of a camera-frame point and, for features with depth or a stereo match, the disparity
// u - u_r = bf / z, which is how RGB-D and stereo constrain depth in the same residual.
//
// The third residual is the disparity, not u_r itself (as ORB-SLAM2 has it), so that it carries only the
// depth measurement's error with that measurement's own variance: an RGB-D sensor's disparity is about ten
// times more precise than a keypoint's position, and u_r = u - disparity would otherwise fold the keypoint
// error into it twice. Weighting depth like a pixel made local BA fit the map to keypoint quantisation noise
// and left the keyframes less accurate than tracking alone had placed them.
#pragma once

#include <Eigen/Core>

namespace modslam {

struct ReprojectionIntrinsics {
  double fx = 1, fy = 1, cx = 0, cy = 0, bf = 0;
};

struct ReprojectionObservation {
  Eigen::Vector3d observed;               // u, v and (stereo only) u_r of the undistorted keypoint
  double sqrt_information = 1;            // of u and v
  double disparity_sqrt_information = 1;  // of u - u_r
  bool stereo = false;
};

// Depth below which a point counts as behind the camera. The projection uses at least this depth so that the
// residual stays finite and continuous while an iterate passes a point behind a camera; such an observation
// is always an outlier.
inline constexpr double kMinProjectionDepth = 1e-3;

// Writes 2 or 3 residuals (observed - predicted, times sqrt_information) of the camera-frame point p and,
// when asked, d(residual)/dp (all three rows). Returns whether p is in front of the camera.
inline bool reprojectionResidual(const ReprojectionObservation& m, const ReprojectionIntrinsics& k,
                                 const Eigen::Vector3d& p, double* residual,
                                 Eigen::Matrix3d* d_residual_d_p) {
  const bool in_front = p.z() > kMinProjectionDepth;
  const double inv_z = 1.0 / (in_front ? p.z() : kMinProjectionDepth);
  const double u = k.fx * p.x() * inv_z + k.cx;
  const double v = k.fy * p.y() * inv_z + k.cy;
  const double s = m.sqrt_information;
  residual[0] = s * (m.observed.x() - u);
  residual[1] = s * (m.observed.y() - v);
  if (m.stereo)
    residual[2] = m.disparity_sqrt_information * ((m.observed.x() - m.observed.z()) - k.bf * inv_z);
  if (!d_residual_d_p) return in_front;
  // The depth entries vanish where the depth is clamped, matching the constant predicted value there.
  const double inv_z2 = in_front ? inv_z * inv_z : 0.0;
  d_residual_d_p->row(0) << -s * k.fx * inv_z, 0, s * k.fx * p.x() * inv_z2;
  d_residual_d_p->row(1) << 0, -s * k.fy * inv_z, s * k.fy * p.y() * inv_z2;
  d_residual_d_p->row(2) << 0, 0, m.disparity_sqrt_information * k.bf * inv_z2;
  return in_front;
}

}  // namespace modslam
