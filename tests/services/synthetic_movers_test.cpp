#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/walking_movers.hpp"

namespace modslam::synthetic {
namespace {

// The count the documentation recommends for "movers covering up to half the image".
constexpr int kDefaultMovers = 3;

const TexturedRoomScene& scene() {
  static const TexturedRoomScene instance(1);
  return instance;
}

const Trajectory& loop() {
  static const Trajectory trajectory = makeSyntheticTrajectory(TrajectoryKind::kLoop, 600, 30.0);
  return trajectory;
}

const WalkingMovers& loopMovers() {
  static const WalkingMovers movers(scene(), loop(), syntheticRgbdCamera().camera, {kDefaultMovers, 1});
  return movers;
}

// The synthetic camera's field of view at a quarter of its resolution: coverage is a fraction of the image,
// which 1/16 of the rays measure to about a percent.
PinholeCamera smallCamera() {
  return PinholeCamera(160, 120, 525.0 / 4, 525.0 / 4, 79.5, 59.5);
}

double coverage(const cv::Mat& mover_mask) {
  return static_cast<double>(cv::countNonZero(mover_mask)) / mover_mask.total();
}

// The frame at which mover `k` is nearest the middle of the image (in front of the camera).
std::size_t frameFacing(const WalkingMovers& movers, int k, const Trajectory& trajectory) {
  std::size_t best = 0;
  double best_offset = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const Eigen::Vector3d p =
        trajectory[i].T_world_camera.inverse() * movers.box(k, trajectory[i].stamp).centre;
    if (p.z() < 0.5) continue;
    if (std::abs(p.x() / p.z()) < best_offset) {
      best_offset = std::abs(p.x() / p.z());
      best = i;
    }
  }
  return best;
}

// Points just inside a box's corners and edges and through its middle.
std::vector<Eigen::Vector3d> samplePoints(const SceneBox& box) {
  std::vector<Eigen::Vector3d> points;
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  for (const double x : {-0.99, 0.0, 0.99})
    for (const double y : {-0.99, 0.0, 0.99})
      for (const double z : {-0.99, -0.3, 0.3, 0.99})
        points.push_back(box.centre + rotateYaw(box.half_size.cwiseProduct(Eigen::Vector3d(x, y, z)), c, s));
  return points;
}

TEST(SyntheticMovers, AreDrawnWithTheirExactDepthInFrontOfWhatTheyHide) {
  const PinholeCamera camera = smallCamera();
  const std::size_t frame = frameFacing(loopMovers(), 0, loop());
  const SE3& pose = loop()[frame].T_world_camera;
  const MoverSnapshot movers = loopMovers().at(loop()[frame].stamp);
  const RenderedRgbd with = renderRgbd(scene(), camera, pose, movers);
  const RenderedRgbd without = renderRgbd(scene(), camera, pose);
  ASSERT_EQ(with.mover.type(), CV_8UC1);
  std::vector<int> all(movers.boxes().size());
  std::iota(all.begin(), all.end(), 0);

  int on_movers = 0, recoloured = 0;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Eigen::Vector3d direction = pose.rotationMatrix() * camera.unproject(Eigen::Vector2d(u, v), 1.0);
      const double room_depth = without.depth.at<float>(v, u);
      MoverHit hit;
      const bool sees_mover = movers.intersect(pose.translation(), direction, all, room_depth, hit);
      const std::string where = "pixel " + std::to_string(u) + "," + std::to_string(v);
      ASSERT_EQ(with.mover.at<uchar>(v, u), sees_mover ? hit.mover + 1 : 0) << where;
      if (!sees_mover) {
        ASSERT_EQ(with.depth.at<float>(v, u), room_depth) << where;
        continue;
      }
      ++on_movers;
      ASSERT_NEAR(with.depth.at<float>(v, u), hit.t, 1e-5 * hit.t) << where;
      ASSERT_LT(with.depth.at<float>(v, u), room_depth) << where;  // the room behind is hidden
      ASSERT_NEAR(with.incidence_cosine.at<float>(v, u), std::abs(hit.normal.dot(direction.normalized())),
                  1e-6)
          << where;
      if (cv::norm(with.colour.at<cv::Vec3b>(v, u), without.colour.at<cv::Vec3b>(v, u), cv::NORM_L1) > 10)
        ++recoloured;
    }
  }
  // Mover 0 crosses close to the camera: a large part of the image, textured like the room.
  EXPECT_GT(on_movers, static_cast<int>(camera.width() * camera.height()) / 5);
  EXPECT_GT(recoloured, on_movers * 8 / 10);
}

TEST(SyntheticMovers, AppearInBothStereoImagesAtTheSameInstant) {
  const StereoCamera stereo{smallCamera(), 0.11};
  const std::size_t frame = frameFacing(loopMovers(), 1, loop());
  const SE3& T_world_left = loop()[frame].T_world_camera;
  const SE3 T_world_right = T_world_left * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.11, 0, 0));
  const MoverSnapshot movers = loopMovers().at(loop()[frame].stamp);
  const RenderedStereo pair = renderStereo(scene(), stereo, T_world_left, movers);
  for (const auto& [image, mask, pose] : {std::tuple(pair.left, pair.left_mover, T_world_left),
                                          std::tuple(pair.right, pair.right_mover, T_world_right)}) {
    const RenderedRgbd view = renderRgbd(scene(), stereo.camera, pose, movers);
    cv::Mat grey;
    cv::cvtColor(view.colour, grey, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::norm(image, grey, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(mask, view.mover, cv::NORM_INF), 0.0);
    EXPECT_GT(coverage(mask), 0.02);
  }
  // Seen from the two ends of the baseline the mover lands on different pixels.
  EXPECT_GT(cv::norm(pair.left_mover, pair.right_mover, cv::NORM_L1), 0.0);
}

TEST(SyntheticMovers, KeepClearOfTheCameraTheRoomAndEachOther) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  // As many movers as each trajectory's view has room for (the hovering camera of `shake` sees one place).
  for (const auto& [kind, count] :
       {std::pair(TrajectoryKind::kLoop, kDefaultMovers), std::pair(TrajectoryKind::kLine, 2),
        std::pair(TrajectoryKind::kFigure8, 3), std::pair(TrajectoryKind::kShake, 1)}) {
    const Trajectory trajectory = makeSyntheticTrajectory(kind, 600, 30.0);
    const WalkingMovers movers(scene(), trajectory, camera, {count, 1});
    ASSERT_EQ(movers.count(), count);
    std::vector<double> fastest(count, 0.0);
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      const double stamp = trajectory[i].stamp;
      const std::string where = trajectoryKindName(kind) + " frame " + std::to_string(i);
      for (int k = 0; k < movers.count(); ++k) {
        const SceneBox box = movers.box(k, stamp);
        EXPECT_NEAR(box.centre.z(), box.half_size.z(), 1e-12) << where;  // standing on the floor
        EXPECT_GE(boxSignedDistance(box, std::cos(box.yaw), std::sin(box.yaw),
                                    trajectory[i].T_world_camera.translation()),
                  0.6)
            << where << " mover " << k;
        for (const Eigen::Vector3d& point : samplePoints(box)) {
          // In the room, outside every fixed object, and outside every other mover.
          ASSERT_GT(scene().clearance(point), 0.0) << where << " mover " << k << " at " << point.transpose();
          for (int other = 0; other < movers.count(); ++other) {
            if (other == k) continue;
            const SceneBox other_box = movers.box(other, stamp);
            ASSERT_GT(boxSignedDistance(other_box, std::cos(other_box.yaw), std::sin(other_box.yaw), point),
                      0.0)
                << where << " mover " << k << " inside mover " << other;
          }
        }
        if (i > 0) {
          const double step = (box.centre - movers.box(k, trajectory[i - 1].stamp).centre).norm() /
                              (stamp - trajectory[i - 1].stamp);
          EXPECT_LE(step, 1.6 + 1e-9) << where << " mover " << k;
          fastest[k] = std::max(fastest[k], step);
        }
      }
    }
    for (int k = 0; k < movers.count(); ++k)
      EXPECT_GE(fastest[k], 0.8 - 1e-9) << trajectoryKindName(kind) << " mover " << k << " never walks";
  }
}

TEST(SyntheticMovers, CoverUpToHalfTheImageOverTheLoop) {
  const PinholeCamera camera = smallCamera();
  std::vector<double> per_frame;
  std::vector<double> per_mover(kDefaultMovers, 0.0);
  for (const StampedPose& pose : loop()) {
    const cv::Mat mask = renderRgbd(scene(), camera, pose.T_world_camera, loopMovers().at(pose.stamp)).mover;
    per_frame.push_back(coverage(mask));
    for (int k = 0; k < kDefaultMovers; ++k) {
      cv::Mat own;
      cv::compare(mask, k + 1, own, cv::CMP_EQ);
      per_mover[k] = std::max(per_mover[k], coverage(own));
    }
  }
  const double peak = *std::max_element(per_frame.begin(), per_frame.end());
  const double mean = std::accumulate(per_frame.begin(), per_frame.end(), 0.0) / per_frame.size();
  const auto visible = std::count_if(per_frame.begin(), per_frame.end(), [](double c) { return c > 0.01; });
  ::testing::Test::RecordProperty("peak_coverage", std::to_string(peak));
  ::testing::Test::RecordProperty("mean_coverage", std::to_string(mean));
  EXPECT_GE(peak, 0.40);
  EXPECT_LE(peak, 0.52);
  // Every mover really passes in front of the camera, and movers are in view for a good part of the loop.
  for (int k = 0; k < kDefaultMovers; ++k)
    EXPECT_GT(per_mover[k], 0.05) << "mover " << k;
  EXPECT_GT(visible, static_cast<long>(loop().size()) / 5);
}

TEST(SyntheticMovers, AreDeterministicFromTheirSeed) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  const WalkingMovers a(scene(), loop(), camera, {2, 7});
  const WalkingMovers b(scene(), loop(), camera, {2, 7});
  const WalkingMovers other(scene(), loop(), camera, {2, 8});
  double difference = 0;
  for (const StampedPose& pose : loop()) {
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(a.pose(k, pose.stamp).matrix(), b.pose(k, pose.stamp).matrix());
      difference = std::max(
          difference, (a.pose(k, pose.stamp).translation() - other.pose(k, pose.stamp).translation()).norm());
    }
  }
  EXPECT_GT(difference, 0.3);
  const std::size_t frame = frameFacing(a, 0, loop());
  const RenderedRgbd view_a =
      renderRgbd(scene(), smallCamera(), loop()[frame].T_world_camera, a.at(loop()[frame].stamp));
  const RenderedRgbd view_b =
      renderRgbd(scene(), smallCamera(), loop()[frame].T_world_camera, b.at(loop()[frame].stamp));
  EXPECT_GT(coverage(view_a.mover), 0.05);
  EXPECT_EQ(cv::norm(view_a.colour, view_b.colour, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(view_a.depth, view_b.depth, cv::NORM_INF), 0.0);
}

TEST(SyntheticMovers, NoneOrNoneInViewLeaveTheRenderingUnchanged) {
  const PinholeCamera camera = smallCamera();
  const WalkingMovers nobody(scene(), loop(), syntheticRgbdCamera().camera, MoverOptions{});
  EXPECT_EQ(nobody.count(), 0);
  // A frame at which no mover is in view, so that the movers' tiles are empty everywhere or cover nothing.
  std::size_t frame = loop().size();
  for (std::size_t i = 0; i < loop().size() && frame == loop().size(); i += 10)
    if (cv::countNonZero(
            renderRgbd(scene(), camera, loop()[i].T_world_camera, loopMovers().at(loop()[i].stamp)).mover) ==
        0)
      frame = i;
  ASSERT_LT(frame, loop().size());
  const SE3& pose = loop()[frame].T_world_camera;
  const RenderedRgbd plain = renderRgbd(scene(), camera, pose);
  for (const MoverSnapshot& movers :
       {MoverSnapshot(), nobody.at(loop()[frame].stamp), loopMovers().at(loop()[frame].stamp)}) {
    const RenderedRgbd view = renderRgbd(scene(), camera, pose, movers);
    EXPECT_EQ(cv::norm(view.colour, plain.colour, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(view.depth, plain.depth, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(view.incidence_cosine, plain.incidence_cosine, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::countNonZero(view.mover), 0);
  }
}

TEST(SyntheticMovers, RejectUnusableOptions) {
  const PinholeCamera camera = syntheticRgbdCamera().camera;
  EXPECT_THROW(WalkingMovers(scene(), loop(), camera, {-1, 1}), std::invalid_argument);
  EXPECT_THROW(WalkingMovers(scene(), {}, camera, {1, 1}), std::invalid_argument);
  MoverOptions peak_above_cap{1, 1};
  peak_above_cap.peak_coverage = 0.6;
  EXPECT_THROW(WalkingMovers(scene(), loop(), camera, peak_above_cap), std::invalid_argument);
  const PinholeCamera distorted(64, 48, 50, 50, 32, 24, RadTanDistortion{0.1, 0, 0, 0, 0});
  EXPECT_THROW(WalkingMovers(scene(), loop(), distorted, {1, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace modslam::synthetic
