// Procedural, non-repeating surface textures for the synthetic scene, stored as mip pyramids so that a
// rendered pixel samples texels prefiltered to its footprint (no shimmer when the camera moves away).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace modslam::synthetic {

class SurfaceTexture {
 public:
  // Generates a texture for a face of `extent_s` x `extent_t` metres: a low-frequency colour background under
  // many random primitives (rectangles, ellipses, lines, bar codes, triangles, outlines) of sizes from a few
  // centimetres to most of a metre, so that corners exist at every viewing distance. `brightness` scales
  // every texel (fixed per-face shading). The same seed always gives the same texels.
  static SurfaceTexture generate(double extent_s, double extent_t, double texels_per_metre,
                                 std::uint64_t seed, double brightness);

  // BGR colour (0..255) at surface coordinates (s, t) in metres, trilinear over the pyramid for a pixel
  // footprint of `footprint` metres. Coordinates outside the face clamp to its border.
  cv::Vec3f sample(double s, double t, double footprint) const;

  // Finest pyramid level (CV_8UC3), row = t, column = s; exposed for tests and inspection.
  const cv::Mat& texels() const { return levels_.front().texels; }

 private:
  struct Level {
    cv::Mat texels;
    double scale_s = 0, scale_t = 0;  // texels per metre along s and t at this level
  };

  cv::Vec3f bilinear(const Level& level, double s, double t) const;

  std::vector<Level> levels_;
};

}  // namespace modslam::synthetic
