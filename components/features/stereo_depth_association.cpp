#include "components/features/stereo_depth_association.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/features/descriptor_matching.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

constexpr const char* kName = "stereo_depth_association";

// ORB finds a corner at neighbouring octaves of its two views; further apart, the descriptors describe
// different image content.
constexpr int kMaxOctaveDifference = 1;
// Half-height of the row band, in units of the right feature's scale: rectification leaves about a pixel of
// row error, and a keypoint detected at octave o is only located to about scale[o] pixels.
constexpr float kRowBandPerScale = 2.0f;
// Limits of the patch and search radii (pixels of the feature's octave): beyond them the patch is no longer
// local and the search window spans unrelated structure.
constexpr int kMaxPatchRadius = 32;
constexpr int kMaxSearchRadius = 32;
constexpr int kMaxPatchSide = 2 * kMaxPatchRadius + 1;
// Patch costs of true matches come from noise and resampling and cluster around their median; 1.4 x median
// is a robust scale of that cluster, and a cost beyond 1.5 of it means the two patches do not show the same
// surface (occlusion, repeated texture, a descriptor false match).
constexpr float kOutlierCostFactor = 1.5f * 1.4f;

using ConfigKeyPath = std::function<std::string(const std::string&)>;

void validate(const StereoDepthAssociation::Options& o, const ConfigKeyPath& key_path) {
  const auto fail = [&](const std::string& key, const std::string& expectation) {
    throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  if (!isDistanceFraction(o.max_descriptor_distance))
    fail("max_descriptor_distance", kDistanceFractionExpectation);
  if (!(o.min_depth > 0) || !std::isfinite(o.min_depth)) fail("min_depth", "a positive number of metres");
  if (!(o.max_depth > o.min_depth) || !std::isfinite(o.max_depth))
    fail("max_depth", "a finite number of metres greater than min_depth");
  if (o.patch_radius < 1 || o.patch_radius > kMaxPatchRadius)
    fail("patch_radius", "an integer in [1, " + std::to_string(kMaxPatchRadius) + "] (pixels)");
  if (o.search_radius < 1 || o.search_radius > kMaxSearchRadius)
    fail("search_radius", "an integer in [1, " + std::to_string(kMaxSearchRadius) + "] (pixels)");
  if (!(o.min_patch_correlation >= -1 && o.min_patch_correlation <= 1))
    fail("min_patch_correlation", "a number in [-1, 1]");
  if (!(o.min_search_correlation >= -1 && o.min_search_correlation <= 1))
    fail("min_search_correlation", "a number in [-1, 1]");
}

StereoDepthAssociation::Options readOptions(Parameters& p) {
  StereoDepthAssociation::Options o;
  o.max_descriptor_distance = p.get<double>("max_descriptor_distance", o.max_descriptor_distance);
  o.min_depth = p.get<double>("min_depth", o.min_depth);
  o.max_depth = p.get<double>("max_depth", o.max_depth);
  o.patch_radius = p.get<int>("patch_radius", o.patch_radius);
  o.search_radius = p.get<int>("search_radius", o.search_radius);
  o.min_patch_correlation = p.get<double>("min_patch_correlation", o.min_patch_correlation);
  o.row_search = p.get<bool>("row_search", o.row_search);
  o.min_search_correlation = p.get<double>("min_search_correlation", o.min_search_correlation);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

void checkFeatures(const FeatureSet* features, const char* which) {
  const std::string prefix = std::string("stereo depth association: ") + which + " features ";
  if (!features) throw std::invalid_argument(prefix + "missing");
  if (const std::string problem = binaryDescriptorProblem(*features); !problem.empty())
    throw std::invalid_argument(prefix + "have " + problem);
  const int levels = static_cast<int>(features->pyramid.scale.size());
  for (const Keypoint& kp : features->keypoints)
    if (kp.octave < 0 || kp.octave >= levels)
      throw std::invalid_argument(prefix + "have octave " + std::to_string(kp.octave) + " outside their " +
                                  std::to_string(levels) + "-level pyramid");
}

void checkImage(const cv::Mat& image, const PinholeCamera& camera, const char* which) {
  if (image.type() != CV_8UC1 || image.cols != camera.width() || image.rows != camera.height())
    throw std::invalid_argument(std::string("stereo depth association: ") + which +
                                " image must be CV_8UC1 " + std::to_string(camera.width()) + "x" +
                                std::to_string(camera.height()) + " like the camera, got type " +
                                std::to_string(image.type()) + " " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows));
}

int nearestPixel(float x) {
  return static_cast<int>(std::floor(x + 0.5f));
}

// Right features listed under every image row their band covers, each row sorted by u, so a left feature
// finds its candidates with one binary search in its own row instead of a scan over all right features.
class RowIndex {
 public:
  RowIndex(const FeatureSet& right, int rows) : offsets_(rows + 1, 0) {
    const std::size_t n = right.size();
    std::vector<int> first_row(n), last_row(n);
    for (std::size_t j = 0; j < n; ++j) {
      const Keypoint& kp = right.keypoints[j];
      const float band = kRowBandPerScale * right.pyramid.scale[kp.octave];
      // Rounding both ends keeps every left feature with |v_l - v_r| <= band: rounding is monotonic.
      first_row[j] = std::max(0, nearestPixel(kp.undistorted.y() - band));
      last_row[j] = std::min(rows - 1, nearestPixel(kp.undistorted.y() + band));
      for (int r = first_row[j]; r <= last_row[j]; ++r)
        ++offsets_[r + 1];
    }
    std::partial_sum(offsets_.begin(), offsets_.end(), offsets_.begin());
    features_.resize(offsets_.back());
    u_.resize(offsets_.back());

    // Filling in order of u leaves every row sorted by u.
    std::vector<int> by_u(n);
    std::iota(by_u.begin(), by_u.end(), 0);
    std::sort(by_u.begin(), by_u.end(), [&](int a, int b) {
      return right.keypoints[a].undistorted.x() < right.keypoints[b].undistorted.x();
    });
    std::vector<int> fill(offsets_.begin(), offsets_.end() - 1);
    for (const int j : by_u)
      for (int r = first_row[j]; r <= last_row[j]; ++r) {
        features_[fill[r]] = j;
        u_[fill[r]] = right.keypoints[j].undistorted.x();
        ++fill[r];
      }
  }

  // Positions [begin, end) in features()/u() of the row's entries with u in [u_min, u_max].
  std::pair<int, int> range(int row, float u_min, float u_max) const {
    const auto row_begin = u_.begin() + offsets_[row];
    const auto row_end = u_.begin() + offsets_[row + 1];
    const auto first = std::lower_bound(row_begin, row_end, u_min);
    const auto last = std::upper_bound(first, row_end, u_max);
    return {static_cast<int>(first - u_.begin()), static_cast<int>(last - u_.begin())};
  }
  int feature(int position) const { return features_[position]; }

 private:
  std::vector<int> offsets_;  // row r's entries are [offsets_[r], offsets_[r + 1])
  std::vector<int> features_;
  std::vector<float> u_;
};

// Bilinear samples of a grey image on a regular grid: columns x_start + k * step, rows y_start + j * step.
// The columns are the same on every row, so their pixel offsets and weights are computed once; each row is
// then blended vertically over the contiguous span of pixels those columns touch (a loop the compiler
// vectorises) and interpolated horizontally. The caller keeps the grid inside [0, cols - 1] x [0, rows - 1];
// the clamps only let the last column/row interpolate with weight 1 instead of reading past the image.
class GridSampler {
 public:
  void sample(const cv::Mat& image, float x_start, float y_start, float step, int columns, int rows,
              float* out) {
    const int first = std::min(static_cast<int>(x_start), image.cols - 2);
    offsets_.resize(columns);
    weights_.resize(columns);
    for (int k = 0; k < columns; ++k) {
      const float x = x_start + static_cast<float>(k) * step;
      const int x0 = std::min(static_cast<int>(x), image.cols - 2);
      offsets_[k] = x0 - first;
      weights_[k] = x - static_cast<float>(x0);
    }
    const int span = offsets_[columns - 1] + 2;
    blended_.resize(span);
    for (int j = 0; j < rows; ++j) {
      const float y = y_start + static_cast<float>(j) * step;
      const int y0 = std::min(static_cast<int>(y), image.rows - 2);
      const float wy = y - static_cast<float>(y0);
      const std::uint8_t* top = image.ptr<std::uint8_t>(y0) + first;
      const std::uint8_t* bottom = image.ptr<std::uint8_t>(y0 + 1) + first;
      for (int p = 0; p < span; ++p)
        blended_[p] = static_cast<float>(top[p]) + wy * static_cast<float>(bottom[p] - top[p]);
      float* row = out + j * columns;
      for (int k = 0; k < columns; ++k) {
        const float a = blended_[offsets_[k]];
        row[k] = a + weights_[k] * (blended_[offsets_[k] + 1] - a);
      }
    }
  }

 private:
  std::vector<int> offsets_;
  std::vector<float> weights_, blended_;
};

struct Refined {
  float right_u;
  float cost;  // patch cost at the sub-pixel match, for the outlier test over all matches
};

// Sub-pixel refinement of a descriptor match by patch correlation along the row. Patches are sampled at the
// left feature's octave scale, which is what resampling both images to that pyramid level would give, but
// only where it is needed. Each patch is compared after subtracting its mean, so the two cameras' different
// exposure or gain does not bias the cost. The cost is the sum of absolute differences (SAD).
//
// A parabola through the SAD values at integer steps is pulled towards the nearest step ("pixel locking"),
// by up to ~0.2 steps, i.e. ~0.7 px at octave 7. Because the patches are resampled anyway, a second pass
// resamples the right window centred on the first estimate and fits again over +-1 step: near an integer the
// pull vanishes, and the first pass's bias with it.
class PatchCorrelator {
 public:
  PatchCorrelator(int patch_radius, int search_radius)
      : radius_(patch_radius),
        search_(search_radius),
        side_(2 * patch_radius + 1),
        left_(side_ * side_),
        strip_(side_ * (2 * (patch_radius + search_radius) + 1)),
        column_sums_(2 * (patch_radius + search_radius) + 1),
        costs_(2 * search_radius + 1),
        right_means_(2 * search_radius + 1) {}

  std::optional<Refined> refine(const cv::Mat& left, const cv::Mat& right, float u_left, float v,
                                float u_right, float step, float min_correlation) {
    if (!sampleLeft(left, u_left, v, step)) return std::nullopt;

    if (!correlate(right, u_right, v, step, search_)) return std::nullopt;
    const int best = static_cast<int>(std::min_element(costs_.begin(), costs_.end()) - costs_.begin());
    // A minimum on the window's edge may continue outside it: the descriptor match was not close enough.
    if (best == 0 || best == 2 * search_) return std::nullopt;
    if (correlation(best) < min_correlation) return std::nullopt;
    const auto first = parabolaVertex(costs_[best - 1], costs_[best], costs_[best + 1]);
    if (!first) return std::nullopt;
    const float u_first = u_right + (static_cast<float>(best - search_) + *first) * step;
    const float first_cost = costs_[best];

    // The second pass keeps the first estimate when its window leaves the image or its centre is not the
    // minimum (a cost surface too flat to say more).
    if (!correlate(right, u_first, v, step, 1) || !(costs_[1] <= costs_[0] && costs_[1] <= costs_[2]))
      return Refined{u_first, first_cost};
    const auto second = parabolaVertex(costs_[0], costs_[1], costs_[2]);
    return Refined{second ? u_first + *second * step : u_first, costs_[1]};
  }

  // Row search without a right keypoint: the right-image u in [u_min, u_max] (whole steps of `step` from
  // u_max down) whose patch correlates best with the left feature's, when that correlation reaches
  // `min_correlation` and stands out: every position outside the peak's own lobe (two steps either side)
  // must be at least twice as dissimilar, 1 - zncc, as the peak. Repeated texture and flat regions have
  // several near-equal peaks and are refused; a corner has one. The result seeds refine().
  std::optional<float> search(const cv::Mat& left, const cv::Mat& right, float u_left, float v, float u_min,
                              float u_max, float step, float min_correlation) {
    if (!sampleLeft(left, u_left, v, step)) return std::nullopt;
    const float half_patch = static_cast<float>(radius_) * step;
    u_min = std::max(u_min, half_patch);
    u_max = std::min(u_max, static_cast<float>(right.cols - 1) - half_patch);
    if (!(u_max >= u_min) || !(left_energy_ > 0)) return std::nullopt;
    const int positions = static_cast<int>((u_max - u_min) / step) + 1;
    const int width = side_ + positions - 1;
    search_strip_.resize(static_cast<std::size_t>(side_) * width);
    // Sampled from the left end, so position m is centred at u_first + m * step.
    const float u_first = u_max - static_cast<float>(positions - 1) * step;
    sampler_.sample(right, u_first - half_patch, v - half_patch, step, width, side_, search_strip_.data());
    search_sums_.assign(width, 0.0f);
    search_squares_.assign(width, 0.0f);
    for (int j = 0; j < side_; ++j)
      for (int k = 0; k < width; ++k) {
        const float value = search_strip_[j * width + k];
        search_sums_[k] += value;
        search_squares_[k] += value * value;
      }
    const double samples = static_cast<double>(left_.size());
    zncc_.resize(positions);
    // Sliding sums in double: the energy is a difference of two large sums.
    double window_sum = std::accumulate(search_sums_.begin(), search_sums_.begin() + side_, 0.0);
    double window_squares = std::accumulate(search_squares_.begin(), search_squares_.begin() + side_, 0.0);
    for (int m = 0; m < positions; ++m) {
      if (m > 0) {
        window_sum += search_sums_[m + side_ - 1] - search_sums_[m - 1];
        window_squares += search_squares_[m + side_ - 1] - search_squares_[m - 1];
      }
      // The left patch has zero mean, so its product with the raw window is the covariance term.
      float products[kMaxPatchSide] = {};
      for (int j = 0; j < side_; ++j) {
        const float* l = &left_[j * side_];
        const float* r = &search_strip_[j * width + m];
        for (int k = 0; k < side_; ++k)
          products[k] += l[k] * r[k];
      }
      const double energy = window_squares - window_sum * window_sum / samples;
      zncc_[m] =
          energy > 0 ? static_cast<float>(columnTotal(products) / std::sqrt(left_energy_ * energy)) : -1.0f;
    }
    const int best = static_cast<int>(std::max_element(zncc_.begin(), zncc_.end()) - zncc_.begin());
    if (zncc_[best] < min_correlation) return std::nullopt;
    float rival = -1.0f;
    for (int m = 0; m < positions; ++m)
      if (std::abs(m - best) > 2) rival = std::max(rival, zncc_[m]);
    if (1.0f - rival < 2.0f * (1.0f - zncc_[best])) return std::nullopt;
    return u_first + static_cast<float>(best) * step;
  }

 private:
  // False when the patch would leave the image.
  bool sampleLeft(const cv::Mat& left, float u, float v, float step) {
    const float half_patch = static_cast<float>(radius_) * step;
    if (v - half_patch < 0 || v + half_patch > static_cast<float>(left.rows - 1)) return false;
    if (u - half_patch < 0 || u + half_patch > static_cast<float>(left.cols - 1)) return false;
    sampler_.sample(left, u - half_patch, v - half_patch, step, side_, side_, left_.data());
    float sums[kMaxPatchSide] = {};
    for (int j = 0; j < side_; ++j)
      for (int k = 0; k < side_; ++k)
        sums[k] += left_[j * side_ + k];
    const float left_mean = columnTotal(sums) / static_cast<float>(left_.size());
    float energies[kMaxPatchSide] = {};
    for (int j = 0; j < side_; ++j)
      for (int k = 0; k < side_; ++k) {
        float& value = left_[j * side_ + k];
        value -= left_mean;
        energies[k] += value * value;
      }
    left_energy_ = columnTotal(energies);
    return true;
  }

  // Fills costs_[m] and right_means_[m], m = 0 .. 2 * search, for the right window centred at u_centre +
  // (m - search) * step. False when the strip would leave the image.
  bool correlate(const cv::Mat& right, float u_centre, float v, float step, int search) {
    const float half_strip = static_cast<float>(radius_ + search) * step;
    if (u_centre - half_strip < 0 || u_centre + half_strip > static_cast<float>(right.cols - 1)) return false;
    width_ = side_ + 2 * search;
    // Rectified images: the left patch's rows are the right strip's rows.
    sampler_.sample(right, u_centre - half_strip, v - static_cast<float>(radius_) * step, step, width_, side_,
                    strip_.data());
    std::fill(column_sums_.begin(), column_sums_.begin() + width_, 0.0f);
    for (int j = 0; j < side_; ++j)
      for (int k = 0; k < width_; ++k)
        column_sums_[k] += strip_[j * width_ + k];

    const float samples = static_cast<float>(left_.size());
    float window_sum = std::accumulate(column_sums_.begin(), column_sums_.begin() + side_, 0.0f);
    for (int m = 0; m <= 2 * search; ++m) {
      if (m > 0) window_sum += column_sums_[m + side_ - 1] - column_sums_[m - 1];
      const float right_mean = window_sum / samples;
      float columns[kMaxPatchSide] = {};
      for (int j = 0; j < side_; ++j) {
        const float* l = &left_[j * side_];
        const float* r = &strip_[j * width_ + m];
        for (int k = 0; k < side_; ++k)
          columns[k] += std::abs(l[k] - (r[k] - right_mean));
      }
      costs_[m] = columnTotal(columns);
      right_means_[m] = right_mean;
    }
    return true;
  }

  // Zero-mean normalised cross-correlation of the left patch with the right window at offset m of the last
  // correlate(): 1 for the same pattern up to gain and offset, about 0 for unrelated ones, whatever the
  // contrast. It turns away descriptor matches whose best patch offset is merely the least bad one.
  float correlation(int m) const {
    const float right_mean = right_means_[m];
    float products[kMaxPatchSide] = {}, energies[kMaxPatchSide] = {};
    for (int j = 0; j < side_; ++j) {
      const float* l = &left_[j * side_];
      const float* r = &strip_[j * width_ + m];
      for (int k = 0; k < side_; ++k) {
        const float centred = r[k] - right_mean;
        products[k] += l[k] * centred;
        energies[k] += centred * centred;
      }
    }
    const float product = columnTotal(products);
    const float energy = left_energy_ * columnTotal(energies);
    return energy > 0 ? product / std::sqrt(energy) : -1.0f;
  }

  // Float additions may not be reordered by the compiler, so one running sum over a patch is a chain of
  // dependent additions as long as the patch. The loops above keep one sum per patch column instead
  // (independent, so they vectorise) and add the columns up here.
  float columnTotal(const float* columns) const {
    float total = 0;
    for (int k = 0; k < side_; ++k)
      total += columns[k];
    return total;
  }

  // Offset of the vertex of the parabola through (-1, before), (0, at), (1, after), in [-1, 1].
  static std::optional<float> parabolaVertex(float before, float at, float after) {
    const float curvature = before - 2 * at + after;
    if (!(curvature > 0)) return std::nullopt;  // flat: no texture along the row
    const float offset = 0.5f * (before - after) / curvature;
    if (offset < -1 || offset > 1) return std::nullopt;
    return offset;
  }

  int radius_, search_, side_;
  GridSampler sampler_;
  std::vector<float> left_, strip_, column_sums_, costs_, right_means_;
  std::vector<float> search_strip_, search_sums_, search_squares_, zncc_;
  float left_energy_ = 0;
  int width_ = 0;  // columns of the strip sampled by the last correlate()
};

// The disparities of the first pass's matches on a coarse grid, as bounds for the row search: a feature's
// search interval is what the matches in its own and the eight neighbouring cells span, widened by a
// quarter of the depth either way (a surface between two matched ones, a slanted one) and a pixel.
class DisparitySupport {
 public:
  DisparitySupport(const FeatureSet& features, int width, int height)
      : columns_((width + kCell - 1) / kCell),
        rows_((height + kCell - 1) / kCell),
        low_(static_cast<std::size_t>(columns_) * rows_, std::numeric_limits<float>::max()),
        high_(low_.size(), -1.0f) {
    for (std::size_t i = 0; i < features.size(); ++i) {
      if (!(features.depth[i] > 0)) continue;
      const Keypoint& kp = features.keypoints[i];
      const auto cell = cellOf(kp.undistorted.x(), kp.undistorted.y());
      if (!cell) continue;
      const float disparity = kp.undistorted.x() - features.right_u[i];
      low_[*cell] = std::min(low_[*cell], disparity);
      high_[*cell] = std::max(high_[*cell], disparity);
    }
  }

  std::optional<std::pair<float, float>> around(float u, float v) const {
    const int column = static_cast<int>(u) / kCell, row = static_cast<int>(v) / kCell;
    float low = std::numeric_limits<float>::max(), high = -1.0f;
    for (int r = std::max(0, row - 1); r <= std::min(rows_ - 1, row + 1); ++r)
      for (int c = std::max(0, column - 1); c <= std::min(columns_ - 1, column + 1); ++c) {
        low = std::min(low, low_[r * columns_ + c]);
        high = std::max(high, high_[r * columns_ + c]);
      }
    if (high < 0) return std::nullopt;
    return std::pair{0.75f * low - 1.0f, 1.33f * high + 1.0f};
  }

 private:
  static constexpr int kCell = 32;  // level-0 pixels: a few matched features per cell on typical images

  std::optional<std::size_t> cellOf(float u, float v) const {
    if (u < 0 || v < 0) return std::nullopt;
    const int column = static_cast<int>(u) / kCell, row = static_cast<int>(v) / kCell;
    if (column >= columns_ || row >= rows_) return std::nullopt;
    return static_cast<std::size_t>(row) * columns_ + column;
  }

  int columns_, rows_;
  std::vector<float> low_, high_;
};

// The second pass, for left features whose corner the right image's detector did not report (on outdoor
// images about half of them): each is searched for along its row, by patch correlation alone, within the
// disparities its matched neighbours span. The neighbours bound the search, which keeps it short and
// makes a false peak unlikely; a feature with no matched neighbour is left without depth.
void searchRows(const StereoDepthInput& input, const StereoDepthAssociation::Options& options,
                FeatureSet& result, float max_cost, PatchCorrelator& correlator) {
  const PinholeCamera& camera = input.camera->camera;
  const float bf = static_cast<float>(input.camera->bf());
  const float min_disparity = bf / static_cast<float>(options.max_depth);
  const float max_disparity = bf / static_cast<float>(options.min_depth);
  const DisparitySupport support(result, camera.width(), camera.height());
  for (std::size_t i = 0; i < result.size(); ++i) {
    if (result.depth[i] > 0) continue;
    const Keypoint& kp = result.keypoints[i];
    const float u = kp.undistorted.x(), v = kp.undistorted.y();
    const auto range = support.around(u, v);
    if (!range) continue;
    const float low = std::max(min_disparity, range->first), high = std::min(max_disparity, range->second);
    if (!(high >= low)) continue;
    const float step = result.pyramid.scale[kp.octave];
    const auto seed = correlator.search(input.left_grey, input.right_grey, u, v, u - high, u - low, step,
                                        static_cast<float>(options.min_search_correlation));
    if (!seed) continue;
    const auto refined = correlator.refine(input.left_grey, input.right_grey, u, v, *seed, step,
                                           static_cast<float>(options.min_search_correlation));
    if (!refined || refined->cost > max_cost) continue;
    const float disparity = u - refined->right_u;
    if (disparity < min_disparity || disparity > max_disparity) continue;
    result.depth[i] = bf / disparity;
    result.right_u[i] = refined->right_u;
  }
}

}  // namespace

StereoDepthAssociation::StereoDepthAssociation(Parameters& parameters)
    : StereoDepthAssociation(readOptions(parameters)) {}

StereoDepthAssociation::StereoDepthAssociation(const Options& options) : options_(options) {
  validate(options_, [](const std::string& key) { return std::string(kName) + "." + key; });
}

FeatureSet StereoDepthAssociation::extract(const StereoDepthInput& input) {
  if (!input.camera) throw std::invalid_argument("stereo depth association: no camera given");
  checkFeatures(input.left, "left");
  checkFeatures(input.right, "right");
  if (input.left->descriptor_kind != input.right->descriptor_kind)
    throw std::invalid_argument("stereo depth association: left features have " +
                                describe(input.left->descriptor_kind) + " descriptors, right features " +
                                describe(input.right->descriptor_kind));
  const PinholeCamera& camera = input.camera->camera;
  checkImage(input.left_grey, camera, "left");
  checkImage(input.right_grey, camera, "right");
  if (!(input.camera->baseline > 0))
    throw std::invalid_argument("stereo depth association: the camera's baseline must be positive");

  const FeatureSet& left = *input.left;
  const FeatureSet& right = *input.right;
  FeatureSet result = left;
  result.depth.assign(left.size(), -1.0f);
  result.right_u.assign(left.size(), -1.0f);
  if (left.size() == 0 || right.size() == 0) return result;

  const int descriptor_bytes = left.descriptor_kind.bytes();
  const int max_descriptor_distance = distanceInBits(options_.max_descriptor_distance, left.descriptor_kind);
  const float bf = static_cast<float>(input.camera->bf());
  const float min_disparity = bf / static_cast<float>(options_.max_depth);
  const float max_disparity = bf / static_cast<float>(options_.min_depth);
  const RowIndex index(right, camera.height());
  PatchCorrelator correlator(options_.patch_radius, options_.search_radius);

  std::vector<std::size_t> matched;
  std::vector<float> costs;
  for (std::size_t i = 0; i < left.size(); ++i) {
    const Keypoint& kp = left.keypoints[i];
    const float u = kp.undistorted.x(), v = kp.undistorted.y();
    const int row = nearestPixel(v);
    if (row < 0 || row >= camera.height()) continue;

    int best_distance = max_descriptor_distance + 1;
    int best_right = -1;
    const auto [begin, end] = index.range(row, u - max_disparity, u - min_disparity);
    for (int position = begin; position < end; ++position) {
      const int j = index.feature(position);
      const Keypoint& candidate = right.keypoints[j];
      if (std::abs(candidate.octave - kp.octave) > kMaxOctaveDifference) continue;
      if (std::abs(candidate.undistorted.y() - v) > kRowBandPerScale * right.pyramid.scale[candidate.octave])
        continue;
      const int distance = hammingDistance(left.descriptors.ptr<std::uint8_t>(static_cast<int>(i)),
                                           right.descriptors.ptr<std::uint8_t>(j), descriptor_bytes);
      if (distance < best_distance) {
        best_distance = distance;
        best_right = j;
      }
    }
    if (best_right < 0) continue;

    const auto refined = correlator.refine(
        input.left_grey, input.right_grey, u, v, right.keypoints[best_right].undistorted.x(),
        left.pyramid.scale[kp.octave], static_cast<float>(options_.min_patch_correlation));
    if (!refined) continue;
    const float disparity = u - refined->right_u;
    if (disparity < min_disparity || disparity > max_disparity) continue;
    result.depth[i] = bf / disparity;
    result.right_u[i] = refined->right_u;
    matched.push_back(i);
    costs.push_back(refined->cost);
  }
  if (matched.empty()) return result;

  std::vector<float> sorted = costs;
  const auto middle = sorted.begin() + sorted.size() / 2;
  std::nth_element(sorted.begin(), middle, sorted.end());
  const float threshold = kOutlierCostFactor * *middle;
  for (std::size_t m = 0; m < matched.size(); ++m)
    if (costs[m] > threshold) result.depth[matched[m]] = result.right_u[matched[m]] = -1.0f;
  if (options_.row_search) searchRows(input, options_, result, threshold, correlator);
  return result;
}

std::string StereoDepthAssociation::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal(kName, kind);
}

void StereoDepthAssociation::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<StereoDepthInput>, StereoDepthAssociation>(
      kName,
      "rectified stereo: binary descriptor match along the row band, SAD patch refinement, sub-pixel depth");
}

}  // namespace modslam
