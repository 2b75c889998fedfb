#include "components/features/extractor_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace modslam {
namespace {

struct QuadNode {
  float x0, y0, x1, y1;  // the node's box [x0, x1) x [y0, y1)
  int begin, end;        // its keypoints: order[begin, end)
  int depth;
  int count() const { return end - begin; }
};

// Order in which nodes are split: shallowest first, so the image is subdivided evenly (like a breadth-first
// split, one depth at a time); within a depth the most crowded node first, as that is where splitting
// separates the most keypoints. `begin` breaks remaining ties, so the result does not depend on the heap.
bool splitsLater(const QuadNode& a, const QuadNode& b) {
  if (a.depth != b.depth) return a.depth > b.depth;
  if (a.count() != b.count()) return a.count() < b.count();
  return a.begin > b.begin;
}

bool stronger(const std::vector<cv::KeyPoint>& keypoints, int a, int b) {
  const float ra = keypoints[static_cast<std::size_t>(a)].response;
  const float rb = keypoints[static_cast<std::size_t>(b)].response;
  return ra > rb || (ra == rb && a < b);
}

}  // namespace

void requireGreyImage(const cv::Mat& image, const char* component) {
  if (!image.empty() && image.type() != CV_8UC1)
    throw std::invalid_argument(std::string(component) + ": the image must be CV_8UC1 (grey), got type " +
                                std::to_string(image.type()));
}

std::vector<int> distributeEvenly(const std::vector<cv::KeyPoint>& keypoints, const cv::Rect& region,
                                  int target) {
  std::vector<int> selected;
  if (target <= 0 || keypoints.empty()) return selected;

  std::vector<int> order(keypoints.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = static_cast<int>(i);
  auto x = [&](int i) { return keypoints[static_cast<std::size_t>(i)].pt.x; };
  auto y = [&](int i) { return keypoints[static_cast<std::size_t>(i)].pt.y; };

  std::vector<QuadNode> heap;  // nodes that can still be split
  std::vector<QuadNode> done;  // nodes with one keypoint
  std::size_t nodes = 0;
  auto add = [&](const QuadNode& node) {
    if (node.count() == 0) return;
    ++nodes;
    // A node under one pixel is not split further: FAST corners are distinct integer pixels, so it holds
    // one, while multi-scale detectors may place several at one spot (it keeps the strongest of them).
    if (node.count() == 1 || (node.x1 - node.x0 < 1.0f && node.y1 - node.y0 < 1.0f)) {
      done.push_back(node);
    } else {
      heap.push_back(node);
      std::push_heap(heap.begin(), heap.end(), splitsLater);
    }
  };

  // Roots: about square strips along the longer side, so that quadrants stay about square on wide images.
  const float x0 = static_cast<float>(region.x), y0 = static_cast<float>(region.y);
  const float x1 = static_cast<float>(region.x + region.width),
              y1 = static_cast<float>(region.y + region.height);
  const bool wide = region.width >= region.height;
  const int strips =
      std::max(1, static_cast<int>(std::lround(wide ? static_cast<double>(region.width) / region.height
                                                    : static_cast<double>(region.height) / region.width)));
  int begin = 0;
  for (int k = 0; k < strips; ++k) {
    const float lo = wide ? x0 + (x1 - x0) * k / strips : y0 + (y1 - y0) * k / strips;
    const float hi = k + 1 == strips
                         ? (wide ? x1 : y1)
                         : (wide ? x0 + (x1 - x0) * (k + 1) / strips : y0 + (y1 - y0) * (k + 1) / strips);
    const auto last =
        std::partition(order.begin() + begin, order.end(), [&](int i) { return (wide ? x(i) : y(i)) < hi; });
    const int end = static_cast<int>(last - order.begin());
    add(wide ? QuadNode{lo, y0, hi, y1, begin, end, 0} : QuadNode{x0, lo, x1, hi, begin, end, 0});
    begin = end;
  }

  while (nodes < static_cast<std::size_t>(target) && !heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), splitsLater);
    const QuadNode node = heap.back();
    heap.pop_back();
    --nodes;
    const float xm = 0.5f * (node.x0 + node.x1), ym = 0.5f * (node.y0 + node.y1);
    const auto first = order.begin() + node.begin, last = order.begin() + node.end;
    const auto top_end = std::partition(first, last, [&](int i) { return y(i) < ym; });
    const auto top_mid = std::partition(first, top_end, [&](int i) { return x(i) < xm; });
    const auto bottom_mid = std::partition(top_end, last, [&](int i) { return x(i) < xm; });
    auto index = [&](auto it) { return static_cast<int>(it - order.begin()); };
    const int depth = node.depth + 1;
    add({node.x0, node.y0, xm, ym, node.begin, index(top_mid), depth});
    add({xm, node.y0, node.x1, ym, index(top_mid), index(top_end), depth});
    add({node.x0, ym, xm, node.y1, index(top_end), index(bottom_mid), depth});
    add({xm, ym, node.x1, node.y1, index(bottom_mid), node.end, depth});
  }

  selected.reserve(nodes);
  for (const auto* group : {&done, &heap})
    for (const QuadNode& node : *group)
      selected.push_back(*std::min_element(order.begin() + node.begin, order.begin() + node.end,
                                           [&](int a, int b) { return stronger(keypoints, a, b); }));
  // The last split can overshoot by up to three nodes; drop the weakest to honour the budget exactly.
  if (selected.size() > static_cast<std::size_t>(target)) {
    std::nth_element(selected.begin(), selected.begin() + target, selected.end(),
                     [&](int a, int b) { return stronger(keypoints, a, b); });
    selected.resize(static_cast<std::size_t>(target));
  }
  std::sort(selected.begin(), selected.end());
  return selected;
}

cv::Size bucketGrid(cv::Size image, int cell_size) {
  auto cells = [&](int length) {
    return std::max(1, static_cast<int>(std::lround(static_cast<double>(length) / cell_size)));
  };
  return {cells(image.width), cells(image.height)};
}

std::vector<int> bucketByResponse(const std::vector<cv::KeyPoint>& keypoints, cv::Size image, int target,
                                  int cell_size) {
  std::vector<int> selected;
  if (target <= 0 || keypoints.empty() || image.width <= 0 || image.height <= 0) return selected;
  const cv::Size grid = bucketGrid(image, cell_size);
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(grid.area()));
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    const cv::Point2f& p = keypoints[i].pt;
    const int c = std::clamp(static_cast<int>(std::floor(p.x * grid.width / image.width)), 0, grid.width - 1);
    const int r =
        std::clamp(static_cast<int>(std::floor(p.y * grid.height / image.height)), 0, grid.height - 1);
    cells[static_cast<std::size_t>(r * grid.width + c)].push_back(static_cast<int>(i));
  }
  auto by_strength = [&](int a, int b) { return stronger(keypoints, a, b); };
  for (std::vector<int>& cell : cells)
    std::sort(cell.begin(), cell.end(), by_strength);

  std::vector<int> rank;  // the keypoints of one rank, over all cells
  for (std::size_t r = 0; selected.size() < static_cast<std::size_t>(target); ++r) {
    rank.clear();
    for (const std::vector<int>& cell : cells)
      if (r < cell.size()) rank.push_back(cell[r]);
    if (rank.empty()) break;
    const std::size_t room = static_cast<std::size_t>(target) - selected.size();
    if (rank.size() > room) {
      std::nth_element(rank.begin(), rank.begin() + static_cast<std::ptrdiff_t>(room), rank.end(),
                       by_strength);
      rank.resize(room);
    }
    selected.insert(selected.end(), rank.begin(), rank.end());
  }
  std::sort(selected.begin(), selected.end());
  return selected;
}

int pyramidLevelOfSize(float size, float finest_size, const ScalePyramid& pyramid) {
  const double level = std::log(static_cast<double>(size) / finest_size) / std::log(pyramid.scale_factor);
  // A non-positive size gives -inf or NaN, both clamped to the finest level.
  if (!(level > 0)) return 0;
  return static_cast<int>(std::min<double>(std::lround(level), pyramid.levels - 1));
}

void undistortKeypoints(std::vector<Keypoint>& keypoints, const PinholeCamera* camera) {
  const bool distorted = camera && !camera->distortion().isZero();
  for (Keypoint& kp : keypoints)
    kp.undistorted = distorted ? camera->undistort(kp.raw.cast<double>()).cast<float>() : kp.raw;
}

FeatureSet featureSetFromDetections(const DescriptorKind& kind, const ScalePyramid& pyramid,
                                    const std::vector<cv::KeyPoint>& keypoints,
                                    const std::vector<int>& octaves, const cv::Mat& descriptors,
                                    const PinholeCamera* camera) {
  const int count = static_cast<int>(keypoints.size());
  if (octaves.size() != keypoints.size() ||
      (count > 0 &&
       (descriptors.rows != count || descriptors.cols != kind.bytes() || descriptors.type() != CV_8UC1)))
    throw std::invalid_argument("featureSetFromDetections: " + std::to_string(count) + " keypoints, " +
                                std::to_string(octaves.size()) + " levels and a " +
                                std::to_string(descriptors.rows) + " x " + std::to_string(descriptors.cols) +
                                " descriptor matrix of type " + std::to_string(descriptors.type()) +
                                " do not make " + describe(kind) + " features");
  FeatureSet features;
  features.descriptor_kind = kind;
  features.pyramid = pyramid;
  features.keypoints.reserve(keypoints.size());
  for (int i = 0; i < count; ++i) {
    const cv::KeyPoint& detected = keypoints[static_cast<std::size_t>(i)];
    const int octave = octaves[static_cast<std::size_t>(i)];
    if (octave < 0 || octave >= pyramid.levels)
      throw std::invalid_argument("featureSetFromDetections: level " + std::to_string(octave) +
                                  " outside the pyramid of " + std::to_string(pyramid.levels));
    Keypoint kp;
    kp.raw = {detected.pt.x, detected.pt.y};
    kp.undistorted = kp.raw;  // until undistortKeypoints below
    const float angle = detected.angle < 0 ? -1.0f : std::fmod(detected.angle, 360.0f);
    kp.angle_deg = angle;
    kp.response = detected.response;
    kp.octave = octave;
    features.keypoints.push_back(kp);
  }
  undistortKeypoints(features.keypoints, camera);

  features.descriptors.create(count, kind.bytes(), CV_8UC1);
  if (count > 0) descriptors.copyTo(features.descriptors);
  const int padding = 8 * kind.bytes() - kind.bits;
  if (padding > 0) {
    // Bits are numbered from the least significant bit of each byte (bit i is byte i / 8, bit i % 8, as
    // OpenCV's binary descriptors set them), so the padding is the top `padding` bits of the last byte.
    const auto keep = static_cast<std::uint8_t>(0xFFu >> padding);
    for (int i = 0; i < count; ++i)
      features.descriptors.at<std::uint8_t>(i, kind.bytes() - 1) &= keep;
  }
  return features;
}

}  // namespace modslam
