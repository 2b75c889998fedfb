// Stereo depth association as the tracker calls it on every stereo frame: 1000 left and 1000 right ORB
// features of a synthetic rectified 752x480 pair (two textured fronto-parallel planes at 20.4 and 35.8 px
// disparity, independent noise and a gain difference between the cameras). Features come from the project's
// OrbExtractor and, for comparison, from OpenCV's ORB, whose more repeatable keypoints give more matches to
// refine. Repetitions report the median time per call; `associated` counts left features given a depth.
#include <algorithm>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "components/features/orb_extractor.hpp"
#include "components/features/stereo_depth_association.hpp"

namespace modslam {
namespace {

const StereoCamera kCamera{PinholeCamera(752, 480, 450.0, 450.0, 375.5, 239.5), 0.11};

cv::Mat makeTexture(std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(480, 752, CV_8UC1);
  for (int v = 0; v < image.rows; ++v)
    for (int u = 0; u < image.cols; ++u)
      image.at<std::uint8_t>(v, u) =
          static_cast<std::uint8_t>(80 + (u + v) * 100 / (image.cols + image.rows));
  for (int i = 0; i < 700; ++i) {
    const cv::Point centre(rng.uniform(0, image.cols), rng.uniform(0, image.rows));
    const cv::Scalar colour(rng.uniform(0, 256));
    if (rng.uniform(0, 2) == 0)
      cv::circle(image, centre, rng.uniform(3, 40), colour, cv::FILLED, cv::LINE_AA);
    else
      cv::line(image, centre, centre + cv::Point(rng.uniform(-40, 40), rng.uniform(-40, 40)), colour,
               rng.uniform(1, 4), cv::LINE_AA);
  }
  cv::GaussianBlur(image, image, cv::Size(), 0.8);
  return image;
}

cv::Mat addNoise(const cv::Mat& image, double gain, double offset, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(image.size(), CV_32FC1), noisy;
  rng.fill(noise, cv::RNG::NORMAL, 0, 2.0);
  image.convertTo(noisy, CV_32FC1, gain, offset);
  noisy += noise;
  noisy.convertTo(noisy, CV_8UC1);
  return noisy;
}

struct Pair {
  cv::Mat left, right;
  FeatureSet left_features, right_features;
};

FeatureSet openCvOrb(const cv::Mat& image) {
  std::vector<cv::KeyPoint> keypoints;
  FeatureSet features;
  cv::ORB::create(1000, 1.2f, 8)->detectAndCompute(image, cv::noArray(), keypoints, features.descriptors);
  features.descriptor_kind = kOrbDescriptorKind;
  features.pyramid = ScalePyramid::make(8, 1.2f);
  for (const cv::KeyPoint& kp : keypoints) {
    Keypoint k;
    k.raw = k.undistorted = Eigen::Vector2f(kp.pt.x, kp.pt.y);
    k.octave = kp.octave;
    k.angle_deg = kp.angle;
    features.keypoints.push_back(k);
  }
  return features;
}

Pair makePair(bool use_opencv) {
  const cv::Mat scene = makeTexture(1);
  cv::Mat map_x(scene.size(), CV_32FC1), map_y(scene.size(), CV_32FC1);
  for (int v = 0; v < scene.rows; ++v)
    for (int u = 0; u < scene.cols; ++u) {
      map_x.at<float>(v, u) = static_cast<float>(u) + (v < scene.rows / 2 ? 20.375f : 35.8125f);
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  cv::Mat shifted;
  cv::remap(scene, shifted, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  Pair pair{addNoise(scene, 1.0, 0.0, 2), addNoise(shifted, 0.9, 12.0, 3), {}, {}};
  if (use_opencv) {
    pair.left_features = openCvOrb(pair.left);
    pair.right_features = openCvOrb(pair.right);
  } else {
    OrbExtractor extractor(OrbExtractorOptions{});
    pair.left_features = extractor.extract({pair.left, &kCamera.camera});
    pair.right_features = extractor.extract({pair.right, &kCamera.camera});
  }
  return pair;
}

void run(benchmark::State& state, const Pair& pair) {
  StereoDepthAssociation association{StereoDepthAssociation::Options{}};
  const StereoDepthInput input{&pair.left_features, &pair.right_features, pair.left, pair.right, &kCamera};
  std::size_t associated = 0;
  for (auto _ : state) {
    const FeatureSet result = association.extract(input);
    associated =
        result.size() - static_cast<std::size_t>(std::count(result.depth.begin(), result.depth.end(), -1.0f));
    benchmark::DoNotOptimize(result);
  }
  state.counters["left"] = static_cast<double>(pair.left_features.size());
  state.counters["right"] = static_cast<double>(pair.right_features.size());
  state.counters["associated"] = static_cast<double>(associated);
}

void BM_StereoDepthAssociation_OrbExtractor(benchmark::State& state) {
  static const Pair pair = makePair(false);
  run(state, pair);
}
void BM_StereoDepthAssociation_OpenCvOrb(benchmark::State& state) {
  static const Pair pair = makePair(true);
  run(state, pair);
}
BENCHMARK(BM_StereoDepthAssociation_OrbExtractor)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(10)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_StereoDepthAssociation_OpenCvOrb)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(10)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
