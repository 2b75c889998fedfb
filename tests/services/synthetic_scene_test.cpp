#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "services/synthetic/surface_texture.hpp"
#include "services/synthetic/textured_room_scene.hpp"

namespace modslam::synthetic {
namespace {

const TexturedRoomScene& scene() {
  static const TexturedRoomScene instance(1);
  return instance;
}

TEST(SyntheticSurfaceTexture, IsDeterministicFromItsSeed) {
  const SurfaceTexture a = SurfaceTexture::generate(0.6, 0.4, 300.0, 42, 1.0);
  const SurfaceTexture b = SurfaceTexture::generate(0.6, 0.4, 300.0, 42, 1.0);
  const SurfaceTexture c = SurfaceTexture::generate(0.6, 0.4, 300.0, 43, 1.0);
  ASSERT_EQ(a.texels().size(), cv::Size(180, 120));
  EXPECT_EQ(cv::norm(a.texels(), b.texels(), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.texels(), c.texels(), cv::NORM_L1) / a.texels().total(), 20.0);
}

TEST(SyntheticSurfaceTexture, HasContrastEverywhere) {
  // Every 3 cm square of the finest level holds some structure: no flat patch the feature detector could
  // miss.
  const SurfaceTexture texture = SurfaceTexture::generate(2.0, 1.0, 300.0, 7, 1.0);
  cv::Mat grey;
  cv::extractChannel(texture.texels(), grey, 1);
  int flat = 0, cells = 0;
  for (int y = 0; y + 9 <= grey.rows; y += 9) {
    for (int x = 0; x + 9 <= grey.cols; x += 9) {
      cv::Scalar mean, stddev;
      cv::meanStdDev(grey(cv::Rect(x, y, 9, 9)), mean, stddev);
      ++cells;
      if (stddev[0] < 2.0) ++flat;
    }
  }
  EXPECT_LT(flat, cells / 10);
}

TEST(SyntheticSurfaceTexture, MinifiedSamplesArePrefilteredAgainstShimmer) {
  const SurfaceTexture texture = SurfaceTexture::generate(1.0, 1.0, 300.0, 3, 1.0);
  // Moving a sample by one finest texel barely changes a sample whose footprint spans 16 texels, whereas
  // the unfiltered finest level changes a lot: that difference is what a moving camera would see flicker.
  constexpr double kTexel = 1.0 / 300.0;
  double filtered_change = 0, unfiltered_change = 0, filtered_sum = 0;
  int samples = 0;
  for (double t = 0.05; t < 0.95; t += 0.0371) {
    for (double s = 0.05; s < 0.95; s += 0.0413) {
      filtered_change +=
          cv::norm(texture.sample(s, t, 16 * kTexel) - texture.sample(s + kTexel, t, 16 * kTexel));
      unfiltered_change +=
          cv::norm(texture.sample(s, t, 0.5 * kTexel) - texture.sample(s + kTexel, t, 0.5 * kTexel));
      filtered_sum += cv::sum(texture.sample(s, t, 16 * kTexel))[0] / 3;
      ++samples;
    }
  }
  EXPECT_LT(filtered_change / samples, 6.0);
  EXPECT_GT(unfiltered_change / samples, 3.0 * filtered_change / samples);
  // Prefiltering preserves the mean brightness.
  const cv::Scalar mean = cv::mean(texture.texels());
  EXPECT_NEAR(filtered_sum / samples, (mean[0] + mean[1] + mean[2]) / 3, 5.0);
}

TEST(SyntheticSurfaceTexture, MagnifiedSamplesInterpolateTheFinestTexels) {
  const SurfaceTexture texture = SurfaceTexture::generate(1.0, 1.0, 300.0, 3, 1.0);
  const cv::Vec3b texel = texture.texels().at<cv::Vec3b>(100, 40);
  const cv::Vec3f centre = texture.sample((40 + 0.5) / 300.0, (100 + 0.5) / 300.0, 0.5 / 300.0);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(centre[c], texel[c], 1e-3);
  const cv::Vec3b right = texture.texels().at<cv::Vec3b>(100, 41);
  const cv::Vec3f between = texture.sample((41 + 0.0) / 300.0, (100 + 0.5) / 300.0, 0.5 / 300.0);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(between[c], 0.5 * (texel[c] + right[c]), 1e-3);
}

TEST(SyntheticTexturedRoomScene, RayHitsTheWallBehindFreeSpace) {
  const SurfaceHit hit = scene().intersect(Eigen::Vector3d(0, 0, 2.5), Eigen::Vector3d(2, 0, 0));
  EXPECT_NEAR(hit.t, 2.0, 1e-12);  // 4 m with a direction of length 2
  EXPECT_TRUE(hit.normal.isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_NEAR(hit.surface.x(), 3.0, 1e-12);  // y - y_min
  EXPECT_NEAR(hit.surface.y(), 2.5, 1e-12);  // z - z_min
  const SurfaceHit floor = scene().intersect(Eigen::Vector3d(0.5, -0.5, 1.5), Eigen::Vector3d(0, 0, -1));
  EXPECT_NEAR(floor.t, 1.5, 1e-12);
  EXPECT_TRUE(floor.normal.isApprox(Eigen::Vector3d(0, 0, 1)));
}

TEST(SyntheticTexturedRoomScene, RayHitsTheNearestObjectFace) {
  // The pillar stands at (3.2, -1.0) with half size 0.25 and 1.6 m height, in front of the +x wall.
  const SurfaceHit hit = scene().intersect(Eigen::Vector3d(0, -1.0, 0.8), Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(hit.t, 2.95, 1e-12);
  EXPECT_TRUE(hit.normal.isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_GE(hit.face, 6);
  // Just above the pillar the ray reaches the wall.
  const SurfaceHit over = scene().intersect(Eigen::Vector3d(0, -1.0, 1.7), Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(over.t, 4.0, 1e-12);
  EXPECT_LT(over.face, 6);
}

TEST(SyntheticTexturedRoomScene, ClearanceIsSignedDistanceToTheNearestSurface) {
  EXPECT_NEAR(scene().clearance(Eigen::Vector3d(0, 0, 1.0)), 1.0, 1e-12);        // the floor
  EXPECT_NEAR(scene().clearance(Eigen::Vector3d(2.7, -1.0, 0.5)), 0.25, 1e-12);  // the pillar's face
  EXPECT_LT(scene().clearance(Eigen::Vector3d(3.2, -1.0, 0.5)), 0.0);            // inside the pillar
  EXPECT_LT(scene().clearance(Eigen::Vector3d(5.0, 0, 1.0)), 0.0);               // outside the room
}

TEST(SyntheticTexturedRoomScene, AppearanceChangesWithTheSeed) {
  // Same-seed reproducibility is checked per texture above; here the seed must reach every face.
  const TexturedRoomScene other(2);
  for (const Eigen::Vector3d& direction : {Eigen::Vector3d(1, 0.2, 0.1), Eigen::Vector3d(-1, 0.3, -0.2),
                                           Eigen::Vector3d(0.1, 0.2, -1), Eigen::Vector3d(0.2, -1, 0.3)}) {
    const SurfaceHit hit = scene().intersect(Eigen::Vector3d(0, 0, 1.2), direction);
    double difference = 0;
    for (double ds = 0; ds < 0.3; ds += 0.01) {
      SurfaceHit probe = hit;
      probe.surface.x() += ds;
      difference += cv::norm(scene().colour(probe, 0.002) - other.colour(probe, 0.002));
    }
    EXPECT_GT(difference, 30 * 20.0) << "face " << hit.face;
  }
}

}  // namespace
}  // namespace modslam::synthetic
