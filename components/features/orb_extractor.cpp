#include "components/features/orb_extractor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"

namespace modslam {
namespace {

constexpr int kFastBorder = 3;  // radius of FAST's Bresenham circle; FAST skips this border of its image
// cv::ORB uses its learned test pattern (the one ORB vocabularies are trained on) only for this patch size;
// any other size would switch it to a random pattern, so the descriptor patch is not configurable.
constexpr int kDescriptorPatchSize = 31;

// --- Option checks, shared by both constructors so the rules live in one place ----------------------------

struct Rule {
  const char* key;
  bool (*valid)(const OrbExtractorOptions&);
  std::string (*expectation)(const OrbExtractorOptions&);
};

const std::array<Rule, 8> kRules{{
    {"features", [](const OrbExtractorOptions& o) { return o.features >= 1 && o.features <= 100000; },
     [](const OrbExtractorOptions&) -> std::string { return "an integer in [1, 100000]"; }},
    {"levels", [](const OrbExtractorOptions& o) { return o.levels >= 1 && o.levels <= 16; },
     [](const OrbExtractorOptions&) -> std::string { return "an integer in [1, 16]"; }},
    {"scale_factor",
     [](const OrbExtractorOptions& o) { return o.scale_factor > 1.0f && o.scale_factor <= 4.0f; },
     [](const OrbExtractorOptions&) -> std::string { return "greater than 1 and at most 4"; }},
    {"fast_threshold",
     [](const OrbExtractorOptions& o) { return o.fast_threshold >= 1 && o.fast_threshold <= 255; },
     [](const OrbExtractorOptions&) -> std::string { return "an integer in [1, 255]"; }},
    {"min_fast_threshold",
     [](const OrbExtractorOptions& o) {
       return o.min_fast_threshold >= 1 && o.min_fast_threshold <= o.fast_threshold;
     },
     [](const OrbExtractorOptions& o) {
       return "an integer in [1, fast_threshold = " + std::to_string(o.fast_threshold) + "]";
     }},
    {"cell_size", [](const OrbExtractorOptions& o) { return o.cell_size >= 8 && o.cell_size <= 512; },
     [](const OrbExtractorOptions&) -> std::string { return "an integer in [8, 512]"; }},
    {"patch_size",
     [](const OrbExtractorOptions& o) {
       return o.patch_size >= 15 && o.patch_size <= 63 && o.patch_size % 2 == 1;
     },
     [](const OrbExtractorOptions&) -> std::string { return "an odd integer in [15, 63]"; }},
    {"edge_threshold",
     [](const OrbExtractorOptions& o) {
       return o.edge_threshold >= o.patch_size / 2 + 1 && o.edge_threshold <= 256;
     },
     [](const OrbExtractorOptions& o) {
       return "an integer in [patch_size / 2 + 1 = " + std::to_string(o.patch_size / 2 + 1) +
              ", 256] so that every orientation disc lies inside the image";
     }},
}};

const OrbExtractorOptions& checked(const OrbExtractorOptions& options) {
  for (const Rule& rule : kRules)
    if (!rule.valid(options))
      throw std::invalid_argument(std::string("orb_extractor option ") + rule.key + ": must be " +
                                  rule.expectation(options));
  return options;
}

OrbExtractorOptions readOptions(Parameters& p) {
  const OrbExtractorOptions defaults;
  OrbExtractorOptions o;
  o.features = p.get<int>("features", defaults.features);
  o.levels = p.get<int>("levels", defaults.levels);
  o.scale_factor = static_cast<float>(p.get<double>("scale_factor", defaults.scale_factor));
  o.fast_threshold = p.get<int>("fast_threshold", defaults.fast_threshold);
  o.min_fast_threshold = p.get<int>("min_fast_threshold", defaults.min_fast_threshold);
  o.cell_size = p.get<int>("cell_size", defaults.cell_size);
  o.patch_size = p.get<int>("patch_size", defaults.patch_size);
  o.edge_threshold = p.get<int>("edge_threshold", defaults.edge_threshold);
  for (const Rule& rule : kRules)
    if (!rule.valid(o)) throw ConfigError(p.keyPath(rule.key) + ": must be " + rule.expectation(o));
  return o;
}

// --- Construction-time tables ------------------------------------------------------------------------------

// Level i gets a share proportional to its area, (1/s^2)^i of level 0's, so the density of features per
// pixel is the same on every level. Largest-remainder rounding makes the shares add up to `total`.
std::vector<int> shareByArea(int total, int levels, float scale_factor) {
  const double area_ratio = 1.0 / (static_cast<double>(scale_factor) * scale_factor);
  std::vector<double> weight(static_cast<std::size_t>(levels));
  double weight_sum = 0;
  for (int i = 0; i < levels; ++i)
    weight_sum += weight[static_cast<std::size_t>(i)] = std::pow(area_ratio, i);

  std::vector<int> share(static_cast<std::size_t>(levels));
  std::vector<std::pair<double, int>> remainders;
  int assigned = 0;
  for (int i = 0; i < levels; ++i) {
    const double exact = total * weight[static_cast<std::size_t>(i)] / weight_sum;
    share[static_cast<std::size_t>(i)] = static_cast<int>(exact);
    assigned += share[static_cast<std::size_t>(i)];
    remainders.emplace_back(exact - std::floor(exact), i);
  }
  // Larger remainder first; on equal remainders the finer level, whose features are the more precise.
  std::sort(remainders.begin(), remainders.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  for (int k = 0; assigned < total; ++k, ++assigned)
    ++share[static_cast<std::size_t>(remainders[k].second)];
  return share;
}

// --- Even distribution over a level: a quadtree ------------------------------------------------------------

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

// Indices (ascending) of at most `target` keypoints spread evenly over `region`: nodes are split into
// quadrants until there are `target` non-empty nodes (or none can be split), then each node keeps its
// strongest keypoint. Even spread matters more than raw strength for pose estimation: clustered features
// constrain the pose poorly.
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
    // Keypoints are distinct integer pixels, so a node under one pixel holds one; the size test only
    // guarantees termination should two ever coincide.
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

// First index of grid cell k when `length` pixels are cut into `cells` cells; pixel p belongs to cell
// p * cells / length, and this is the inverse of that rounding.
int cellStart(int k, int length, int cells) {
  return (k * length + cells - 1) / cells;
}

}  // namespace

OrbExtractor::OrbExtractor(Parameters& p) : OrbExtractor(readOptions(p)) {}

OrbExtractor::OrbExtractor(const OrbExtractorOptions& options)
    : options_(checked(options)),
      scales_(ScalePyramid::make(options.levels, options.scale_factor)),
      features_per_level_(shareByArea(options.features, options.levels, options.scale_factor)) {
  // Orientation disc: the pixels with dx^2 + dy^2 < (r + 1/2)^2, i.e. <= r^2 + r in integers. The test is
  // symmetric in dx and dy, so the disc looks the same after a rotation by 90 degrees.
  const int radius = options_.patch_size / 2;
  disc_half_width_.resize(static_cast<std::size_t>(radius) + 1);
  for (int dy = 0; dy <= radius; ++dy) {
    int half = 0;
    while ((half + 1) * (half + 1) + dy * dy <= radius * radius + radius)
      ++half;
    disc_half_width_[static_cast<std::size_t>(dy)] = half;
  }

  // Only compute() is used, on one level at a time with octave-0 keypoints, so the detector settings do not
  // matter; they are those of this extractor for whoever inspects the object. edgeThreshold 0 disables
  // compute()'s border filter (KeyPointsFilter::runByImageBorder), which would otherwise drop keypoints
  // and misalign descriptor rows; cv::ORB still pads every level by 23 pixels (its minimum border for
  // the rotated 31x31 pattern), so no test reads outside its buffer.
  descriptor_ = cv::ORB::create(options_.features, options_.scale_factor, options_.levels, 0, 0, 2,
                                cv::ORB::HARRIS_SCORE, kDescriptorPatchSize, options_.fast_threshold);
}

void OrbExtractor::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<ImageFeatureInput>, OrbExtractor>(
      "orb_extractor",
      "ORB: FAST on a scale pyramid, quadtree-distributed, with OpenCV's 256-bit ORB descriptor");
}

std::optional<DescriptorKind> OrbExtractor::producedDescriptors() const {
  return kOrbDescriptorKind;
}

FeatureSet OrbExtractor::extract(const ImageFeatureInput& input) {
  return extractWithPyramid(input).features;
}

// FAST candidates of one level inside `region`, into candidates_. ORB's adaptive threshold asks, per grid
// cell, for corners at fast_threshold and, where a cell has none, at min_fast_threshold. Running FAST per
// cell costs a call per cell (hundreds per frame), so instead one pass covers the level at fast_threshold and
// a second pass at min_fast_threshold covers only the runs of cells in a row that the first left empty.
void OrbExtractor::detect(const cv::Mat& level, const cv::Rect& region) {
  candidates_.clear();
  auto fastIn = [&](const cv::Rect& area, int threshold) {
    const cv::Rect widened(area.x - kFastBorder, area.y - kFastBorder, area.width + 2 * kFastBorder,
                           area.height + 2 * kFastBorder);
    cv::FAST(level(widened), fast_output_, threshold, true);
    for (cv::KeyPoint& kp : fast_output_) {
      kp.pt.x += static_cast<float>(widened.x);
      kp.pt.y += static_cast<float>(widened.y);
      candidates_.push_back(kp);
    }
  };
  fastIn(region, options_.fast_threshold);
  if (options_.min_fast_threshold == options_.fast_threshold) return;

  const int cells_x =
      std::max(1, static_cast<int>(std::lround(static_cast<double>(region.width) / options_.cell_size)));
  const int cells_y =
      std::max(1, static_cast<int>(std::lround(static_cast<double>(region.height) / options_.cell_size)));
  std::vector<char> occupied(static_cast<std::size_t>(cells_x * cells_y), 0);
  for (const cv::KeyPoint& kp : candidates_) {
    const int cx = (static_cast<int>(kp.pt.x) - region.x) * cells_x / region.width;
    const int cy = (static_cast<int>(kp.pt.y) - region.y) * cells_y / region.height;
    occupied[static_cast<std::size_t>(cy * cells_x + cx)] = 1;
  }
  for (int cy = 0; cy < cells_y; ++cy) {
    const int top = region.y + cellStart(cy, region.height, cells_y);
    const int bottom = region.y + cellStart(cy + 1, region.height, cells_y);
    for (int cx = 0; cx < cells_x;) {
      if (occupied[static_cast<std::size_t>(cy * cells_x + cx)]) {
        ++cx;
        continue;
      }
      int run_end = cx + 1;
      while (run_end < cells_x && !occupied[static_cast<std::size_t>(cy * cells_x + run_end)])
        ++run_end;
      const int left = region.x + cellStart(cx, region.width, cells_x);
      const int right = region.x + cellStart(run_end, region.width, cells_x);
      fastIn(cv::Rect(left, top, right - left, bottom - top), options_.min_fast_threshold);
      cx = run_end;
    }
  }
}

// Direction from the keypoint to the intensity centroid of the disc around it, in degrees [0, 360) in image
// coordinates (x right, y down). Rows are taken in pairs +dy / -dy so each pixel is read once.
float OrbExtractor::orientation(const cv::Mat& level, int x, int y) const {
  const std::uint8_t* centre = level.ptr<std::uint8_t>(y) + x;
  const int step = static_cast<int>(level.step1());
  const int radius = static_cast<int>(disc_half_width_.size()) - 1;
  int m10 = 0;
  int m01 = 0;
  for (int dx = -radius; dx <= radius; ++dx)
    m10 += dx * centre[dx];
  for (int dy = 1; dy <= radius; ++dy) {
    const int half = disc_half_width_[static_cast<std::size_t>(dy)];
    const std::uint8_t* below = centre + dy * step;
    const std::uint8_t* above = centre - dy * step;
    int difference = 0;
    for (int dx = -half; dx <= half; ++dx) {
      m10 += dx * (below[dx] + above[dx]);
      difference += below[dx] - above[dx];
    }
    m01 += dy * difference;
  }
  const float angle = cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
  return angle >= 360.0f ? angle - 360.0f : angle;
}

OrbExtraction OrbExtractor::extractWithPyramid(const ImageFeatureInput& input) {
  const cv::Mat& grey = input.grey;
  if (!grey.empty() && grey.type() != CV_8UC1)
    throw std::invalid_argument("orb_extractor: the image must be CV_8UC1 (grey), got type " +
                                std::to_string(grey.type()));

  OrbExtraction result;
  FeatureSet& features = result.features;
  std::vector<cv::Mat>& pyramid = result.pyramid;
  features.descriptor_kind = kOrbDescriptorKind;
  features.pyramid = scales_;
  features.descriptors.create(0, kOrbDescriptorBytes, CV_8UC1);
  if (grey.empty()) return result;

  // The levels are built exactly as cv::ORB builds its own: the scale is float(scale_factor^i) taken in
  // double, the size cvRound(size / scale), each level INTER_LINEAR_EXACT from the one above. That makes the
  // descriptors below equal to cv::ORB::compute on the input image, without building a second pyramid.
  const int levels = options_.levels;
  std::vector<cv::Size> sizes(static_cast<std::size_t>(levels));
  int rows = 0;
  for (int i = 0; i < levels; ++i) {
    const auto s = static_cast<float>(std::pow(static_cast<double>(options_.scale_factor), i));
    sizes[static_cast<std::size_t>(i)] = {std::max(1, cvRound(static_cast<float>(grey.cols) / s)),
                                          std::max(1, cvRound(static_cast<float>(grey.rows) / s))};
    rows += sizes[static_cast<std::size_t>(i)].height;
  }
  // One fresh buffer per frame for all levels: the caller may keep the pyramid.
  cv::Mat buffer(rows, grey.cols, CV_8UC1);
  pyramid.resize(static_cast<std::size_t>(levels));
  for (int i = 0, row = 0; i < levels; ++i) {
    const cv::Rect area(0, row, sizes[static_cast<std::size_t>(i)].width,
                        sizes[static_cast<std::size_t>(i)].height);
    pyramid[static_cast<std::size_t>(i)] = buffer(area);
    row += area.height;
  }
  grey.copyTo(pyramid[0]);
  for (int i = 1; i < levels; ++i)
    cv::resize(pyramid[static_cast<std::size_t>(i) - 1], pyramid[static_cast<std::size_t>(i)],
               sizes[static_cast<std::size_t>(i)], 0, 0, cv::INTER_LINEAR_EXACT);

  const int edge = options_.edge_threshold;
  std::vector<std::uint8_t> descriptor_bytes;
  descriptor_bytes.reserve(static_cast<std::size_t>(options_.features) * kOrbDescriptorBytes);
  features.keypoints.reserve(static_cast<std::size_t>(options_.features));
  int carried = 0;
  for (int i = 0; i < levels; ++i) {
    const cv::Mat& level = pyramid[static_cast<std::size_t>(i)];
    const int target = features_per_level_[static_cast<std::size_t>(i)] + carried;
    const cv::Rect region(edge, edge, level.cols - 2 * edge, level.rows - 2 * edge);
    if (region.width <= 0 || region.height <= 0) {
      carried = target;
      continue;
    }
    detect(level, region);
    const std::vector<int> selected = distributeEvenly(candidates_, region, target);
    carried = target - static_cast<int>(selected.size());
    if (selected.empty()) continue;

    level_keypoints_.clear();
    for (int index : selected) {
      const cv::KeyPoint& candidate = candidates_[static_cast<std::size_t>(index)];
      const int x = static_cast<int>(candidate.pt.x);
      const int y = static_cast<int>(candidate.pt.y);
      level_keypoints_.emplace_back(cv::Point2f(static_cast<float>(x), static_cast<float>(y)),
                                    static_cast<float>(kDescriptorPatchSize), orientation(level, x, y),
                                    candidate.response, 0);
    }
    // One level at a time as octave 0 of its own image: cv::ORB then builds no pyramid, only pads and blurs
    // this level, and uses each keypoint's pixel and angle as given (compute() recomputes no angle). The
    // header covers the level's pixels alone: on a view into `buffer`, cv::ORB's padding of its first level
    // (copyMakeBorder without BORDER_ISOLATED) would read the neighbouring levels instead of reflecting.
    const cv::Mat alone(level.rows, level.cols, CV_8UC1, level.data, level.step);
    descriptor_->compute(alone, level_keypoints_, level_descriptors_);
    // compute() drops keypoints only in its border filter, which edgeThreshold 0 switches off; the features
    // are built from the keypoints it returns all the same, so descriptor rows stay aligned in any case.
    if (level_descriptors_.rows != static_cast<int>(level_keypoints_.size()))
      throw std::logic_error("orb_extractor: cv::ORB::compute returned " +
                             std::to_string(level_descriptors_.rows) + " descriptor rows for " +
                             std::to_string(level_keypoints_.size()) + " keypoints");
    carried += static_cast<int>(selected.size() - level_keypoints_.size());

    // A level-i pixel centre maps to level 0 through the resize's pixel-centre convention (see
    // OrbExtraction).
    const float to0_x = static_cast<float>(grey.cols) / static_cast<float>(level.cols);
    const float to0_y = static_cast<float>(grey.rows) / static_cast<float>(level.rows);
    for (std::size_t k = 0; k < level_keypoints_.size(); ++k) {
      const cv::KeyPoint& described = level_keypoints_[k];
      Keypoint kp;
      kp.raw = {(described.pt.x + 0.5f) * to0_x - 0.5f, (described.pt.y + 0.5f) * to0_y - 0.5f};
      kp.undistorted = kp.raw;
      kp.angle_deg = described.angle;
      kp.response = described.response;
      kp.octave = i;
      features.keypoints.push_back(kp);
      const std::uint8_t* row = level_descriptors_.ptr<std::uint8_t>(static_cast<int>(k));
      descriptor_bytes.insert(descriptor_bytes.end(), row, row + kOrbDescriptorBytes);
    }
  }

  const PinholeCamera* camera = input.camera;
  if (camera && !camera->distortion().isZero())
    for (Keypoint& kp : features.keypoints)
      kp.undistorted = camera->undistort(kp.raw.cast<double>()).cast<float>();

  features.descriptors.create(static_cast<int>(features.keypoints.size()), kOrbDescriptorBytes, CV_8UC1);
  if (!descriptor_bytes.empty())
    std::copy(descriptor_bytes.begin(), descriptor_bytes.end(), features.descriptors.ptr<std::uint8_t>(0));
  return result;
}

}  // namespace modslam
