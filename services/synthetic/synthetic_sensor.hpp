// The simulated sensors: the RGB-D camera and rectified stereo rig the synthetic sequences are recorded with,
// and their noise models (Kinect-like depth noise, dropout and 16-bit quantisation; Gaussian pixel noise).
// A noise level scales every random term; level 0 records the exact rendering (depth still quantised).
#pragma once

#include <opencv2/core.hpp>

#include "core/camera/calibration.hpp"
#include "core/camera/pinhole_camera.hpp"

namespace modslam::synthetic {

// Beyond this range, or when the surface is seen at more than ~80 degrees from its normal, the depth sensor
// returns no measurement (as structured-light sensors do).
constexpr double kMaxSensorDepth = 8.0;
constexpr double kMinIncidenceCosine = 0.17;

// 640x480, fx = fy = 525, (cx, cy) = (319.5, 239.5), no distortion; 5000 depth units per metre (TUM) and a
// virtual baseline of 0.08 m.
RgbdCamera syntheticRgbdCamera();
// The same intrinsics for both images, already rectified, the right camera 0.11 m along +x of the left.
StereoCalibration syntheticStereoCalibration();

// Standard deviation (metres) of the axial depth noise at depth z: level * (0.0012 + 0.0019 (z - 0.4)^2).
double depthNoiseSigma(double z, double level);

// The 16-bit depth image (CV_16UC1, `depth_scale` units per metre, 0 = no measurement) that the sensor
// records for an exact depth image (CV_32FC1, metres) with its per-pixel incidence cosines (CV_32FC1).
cv::Mat recordDepth(const cv::Mat& depth, const cv::Mat& incidence_cosine, double depth_scale, double level,
                    cv::RNG& rng);

// Adds zero-mean Gaussian noise of 2 * level grey levels to every channel of an 8-bit image, in place.
void addPixelNoise(cv::Mat& image, double level, cv::RNG& rng);

}  // namespace modslam::synthetic
