#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"

namespace modslam::synthetic {
namespace {

constexpr int kPatchRadius = 4;

const TexturedRoomScene& scene() {
  static const TexturedRoomScene instance(1);
  return instance;
}

float bilinear(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const auto at = [&](int xi, int yi) { return image.at<float>(yi, xi); };
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
         ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

double ncc(const std::vector<float>& a, const std::vector<float>& b) {
  const double n = static_cast<double>(a.size());
  double mean_a = 0, mean_b = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    mean_a += a[i] / n, mean_b += b[i] / n;
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - mean_a) * (b[i] - mean_b);
    aa += (a[i] - mean_a) * (a[i] - mean_a);
    bb += (b[i] - mean_b) * (b[i] - mean_b);
  }
  return ab / std::sqrt(aa * bb + 1e-12);
}

// One view of the scene: grey image (CV_32F), exact depth and pose.
struct View {
  cv::Mat grey;
  cv::Mat depth;
  SE3 T_world_camera;
};

View renderView(const PinholeCamera& camera, const SE3& T_world_camera) {
  const RenderedRgbd rendered = renderRgbd(scene(), camera, T_world_camera);
  cv::Mat grey;
  cv::cvtColor(rendered.colour, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F);
  return {grey, rendered.depth, T_world_camera};
}

// A patch worth matching: on one surface (no depth edge), and textured in every direction (the weaker
// eigenvalue of its gradient structure tensor is large), so that its position is defined along both axes;
// a patch holding a single straight edge could slide along it.
bool usablePatch(const View& view, const cv::Point& p) {
  const cv::Rect rect(p.x - kPatchRadius, p.y - kPatchRadius, 2 * kPatchRadius + 1, 2 * kPatchRadius + 1);
  double z_min, z_max;
  cv::minMaxLoc(view.depth(rect), &z_min, &z_max);
  if (z_max - z_min > 0.03 * z_min) return false;
  double xx = 0, yy = 0, xy = 0;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    for (int x = rect.x; x < rect.x + rect.width; ++x) {
      const double gx = 0.5 * (view.grey.at<float>(y, x + 1) - view.grey.at<float>(y, x - 1));
      const double gy = 0.5 * (view.grey.at<float>(y + 1, x) - view.grey.at<float>(y - 1, x));
      xx += gx * gx, yy += gy * gy, xy += gx * gy;
    }
  }
  const double weaker = 0.5 * (xx + yy) - std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
  return weaker / rect.area() > 50.0;
}

struct ConsistencyResult {
  int checked = 0;
  int occluded = 0;
  double worst_error = 0;
};

// Takes textured pixels of view A and moves them into view B with A's exact depth and the ground-truth
// poses. B must see the same surface there (its depth agrees) with the same appearance: the patch of A,
// warped pixel by pixel the same way (so perspective distortion does not bias the match), correlates best
// with B at a sub-pixel offset of at most 0.5 px from the prediction.
ConsistencyResult checkConsistency(const PinholeCamera& camera, const View& a, const View& b, int step) {
  const SE3 T_b_a = b.T_world_camera.inverse() * a.T_world_camera;
  ConsistencyResult result;
  for (int v = 24; v < camera.height() - 24; v += step) {
    for (int u = 24; u < camera.width() - 24; u += step) {
      if (!usablePatch(a, cv::Point(u, v))) continue;
      // The whole patch must land inside B and be visible there: predicted depth agrees with B's depth.
      std::vector<float> patch_a;
      std::vector<Eigen::Vector2d> predicted;
      bool inside = true, visible = true;
      for (int dv = -kPatchRadius; dv <= kPatchRadius && inside; ++dv) {
        for (int du = -kPatchRadius; du <= kPatchRadius && inside; ++du) {
          const Eigen::Vector3d p_b =
              T_b_a * camera.unproject(Eigen::Vector2d(u + du, v + dv), a.depth.at<float>(v + dv, u + du));
          const auto projected = camera.project(p_b);
          inside = projected && camera.isInImage(*projected, 4.0);
          if (!inside) break;
          const float depth_b = b.depth.at<float>(cvRound(projected->y()), cvRound(projected->x()));
          visible = visible && std::abs(depth_b - p_b.z()) < 0.01 * p_b.z();
          patch_a.push_back(a.grey.at<float>(v + dv, u + du));
          predicted.push_back(*projected);
        }
      }
      if (!inside) continue;
      if (!visible) {
        ++result.occluded;
        continue;
      }
      // Correlation over sub-pixel offsets: a 0.25 px grid over +-1 px, then 0.05 px around its best cell.
      Eigen::Vector2d best_offset = Eigen::Vector2d::Zero();
      double best_score = -2;
      const auto search = [&](Eigen::Vector2d start, double range, double step_px) {
        for (double dy = -range; dy <= range + 1e-9; dy += step_px) {
          for (double dx = -range; dx <= range + 1e-9; dx += step_px) {
            const Eigen::Vector2d offset = start + Eigen::Vector2d(dx, dy);
            std::vector<float> patch_b;
            for (const Eigen::Vector2d& p : predicted)
              patch_b.push_back(bilinear(b.grey, p.x() + offset.x(), p.y() + offset.y()));
            const double score = ncc(patch_a, patch_b);
            if (score > best_score) best_score = score, best_offset = offset;
          }
        }
      };
      search(Eigen::Vector2d::Zero(), 1.0, 0.25);
      search(best_offset, 0.25, 0.05);
      EXPECT_GT(best_score, 0.9) << "pixel " << u << "," << v;
      EXPECT_LE(best_offset.norm(), 0.5)
          << "pixel " << u << "," << v << " best offset " << best_offset.transpose();
      result.worst_error = std::max(result.worst_error, best_offset.norm());
      ++result.checked;
    }
  }
  return result;
}

void expectConsistentViews(TrajectoryKind kind, int frame_a, int frame_b) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  const Trajectory trajectory = makeSyntheticTrajectory(kind, 600, 30.0);
  const ConsistencyResult result =
      checkConsistency(camera, renderView(camera, trajectory[frame_a].T_world_camera),
                       renderView(camera, trajectory[frame_b].T_world_camera), 24);
  EXPECT_GE(result.checked, 40);
  EXPECT_LE(result.occluded, result.checked / 5);
  ::testing::Test::RecordProperty("points_checked", result.checked);
  ::testing::Test::RecordProperty("worst_reprojection_error_px", std::to_string(result.worst_error));
}

TEST(SyntheticRenderer, PointsReprojectConsistentlyAlongTheLoop) {
  expectConsistentViews(TrajectoryKind::kLoop, 100, 112);
}

TEST(SyntheticRenderer, PointsReprojectConsistentlyAlongTheFigure8) {
  expectConsistentViews(TrajectoryKind::kFigure8, 250, 262);
}

TEST(SyntheticRenderer, DepthIsAlongTheOpticalAxisAndMatchesTheScene) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  const SE3 pose = makeSyntheticTrajectory(TrajectoryKind::kLine, 600, 30.0)[300].T_world_camera;
  const RenderedRgbd view = renderRgbd(scene(), camera, pose);
  ASSERT_EQ(view.colour.type(), CV_8UC3);
  ASSERT_EQ(view.depth.type(), CV_32FC1);
  ASSERT_EQ(view.incidence_cosine.type(), CV_32FC1);
  for (const cv::Point p : {cv::Point(0, 0), cv::Point(319, 239), cv::Point(639, 479), cv::Point(100, 400)}) {
    const Eigen::Vector3d direction =
        pose.rotationMatrix() * camera.unproject(Eigen::Vector2d(p.x, p.y), 1.0);
    const SurfaceHit hit = scene().intersect(pose.translation(), direction);
    EXPECT_NEAR(view.depth.at<float>(p), hit.t, 1e-5);
    EXPECT_NEAR(view.incidence_cosine.at<float>(p), std::abs(hit.normal.dot(direction.normalized())), 1e-6);
  }
}

TEST(SyntheticRenderer, StereoPairIsRectifiedWithTheRigBaseline) {
  const StereoCamera stereo = rectifiedStereoCamera(syntheticStereoCalibration());
  const SE3 T_world_left = makeSyntheticTrajectory(TrajectoryKind::kShake, 600, 30.0)[50].T_world_camera;
  const SE3 T_world_right =
      T_world_left * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(stereo.baseline, 0, 0));
  const RenderedStereo pair = renderStereo(scene(), stereo, T_world_left);
  ASSERT_EQ(pair.left.type(), CV_8UC1);
  ASSERT_EQ(pair.right.type(), CV_8UC1);
  const View left = renderView(stereo.camera, T_world_left);
  const View right = renderView(stereo.camera, T_world_right);
  cv::Mat left_grey, right_grey;
  pair.left.convertTo(left_grey, CV_32F);
  pair.right.convertTo(right_grey, CV_32F);
  EXPECT_EQ(cv::norm(left_grey, left.grey, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(right_grey, right.grey, cv::NORM_INF), 0.0);

  // A point at depth z appears bf / z pixels to the left in the right image, on the same row.
  const Eigen::Vector3d p_left(0.3, -0.2, 2.5);
  const auto in_left = stereo.camera.project(p_left);
  const auto in_right = stereo.camera.project((T_world_right.inverse() * T_world_left) * p_left);
  ASSERT_TRUE(in_left && in_right);
  EXPECT_NEAR(in_left->x() - in_right->x(), stereo.bf() / 2.5, 1e-9);
  EXPECT_NEAR(in_left->y(), in_right->y(), 1e-9);

  const ConsistencyResult result = checkConsistency(stereo.camera, left, right, 24);
  EXPECT_GE(result.checked, 40);
}

TEST(SyntheticRenderer, OrbFindsManyWellSpreadCornersOnEveryTrajectory) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  const cv::Ptr<cv::ORB> orb = cv::ORB::create(1000);
  for (const TrajectoryKind kind :
       {TrajectoryKind::kLoop, TrajectoryKind::kLine, TrajectoryKind::kFigure8, TrajectoryKind::kShake}) {
    const Trajectory trajectory = makeSyntheticTrajectory(kind, 600, 30.0);
    for (const int frame : {0, 230, 470}) {
      cv::Mat grey;
      cv::cvtColor(renderRgbd(scene(), camera, trajectory[frame].T_world_camera).colour, grey,
                   cv::COLOR_BGR2GRAY);
      std::vector<cv::KeyPoint> keypoints;
      orb->detect(grey, keypoints);
      bool occupied[6][8] = {};
      for (const auto& k : keypoints)
        occupied[static_cast<int>(k.pt.y) / 80][static_cast<int>(k.pt.x) / 80] = true;
      int cells = 0;
      for (const auto& row : occupied)
        cells += static_cast<int>(std::count(std::begin(row), std::end(row), true));
      const std::string where = trajectoryKindName(kind) + " frame " + std::to_string(frame);
      EXPECT_GE(keypoints.size(), 500u) << where;
      EXPECT_GE(cells, 39) << where << ": keypoints in only " << cells << " of 48 cells";
    }
  }
}

TEST(SyntheticRenderer, RejectsDistortedCameras) {
  const PinholeCamera distorted(64, 48, 50, 50, 32, 24, RadTanDistortion{0.1, 0, 0, 0, 0});
  EXPECT_THROW(
      renderRgbd(scene(), distorted, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 1.5))),
      std::invalid_argument);
}

}  // namespace
}  // namespace modslam::synthetic
