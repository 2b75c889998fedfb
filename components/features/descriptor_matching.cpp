#include "components/features/descriptor_matching.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <vector>

namespace modslam {

std::string binaryDescriptorProblem(const FeatureSet& features) {
  const DescriptorKind& kind = features.descriptor_kind;
  if (!kind.binary()) return "descriptors are " + describe(kind) + ", not binary";
  const cv::Mat& d = features.descriptors;
  if (static_cast<std::size_t>(d.rows) != features.size() ||
      (d.rows > 0 && (d.type() != CV_8UC1 || d.cols != kind.bytes())))
    return "descriptors of kind " + describe(kind) + " need one CV_8UC1 row of " +
           std::to_string(kind.bytes()) + " bytes per keypoint, got " + std::to_string(d.rows) + " rows of " +
           std::to_string(d.cols) + " columns (type " + std::to_string(d.type()) + ") for " +
           std::to_string(features.size()) + " keypoints";
  return {};
}

std::string descriptorPairProblem(const FeatureSet& a, const std::string& a_name, const FeatureSet& b,
                                  const std::string& b_name) {
  if (std::string problem = binaryDescriptorProblem(a); !problem.empty()) return a_name + ": " + problem;
  if (std::string problem = binaryDescriptorProblem(b); !problem.empty()) return b_name + ": " + problem;
  if (a.descriptor_kind != b.descriptor_kind)
    return a_name + " has " + describe(a.descriptor_kind) + " descriptors but " + b_name + " has " +
           describe(b.descriptor_kind);
  return {};
}

std::size_t distinctiveDescriptorIndex(std::span<const std::uint8_t* const> descriptors, int bytes) {
  const std::size_t n = descriptors.size();
  if (n == 0) throw std::invalid_argument("distinctiveDescriptorIndex: empty descriptor set");
  if (n <= 2) return 0;  // with one or two descriptors every choice has the same median distance

  std::vector<int> distances(n * n, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      distances[i * n + j] = distances[j * n + i] = hammingDistance(descriptors[i], descriptors[j], bytes);

  std::size_t best = 0;
  int best_median = std::numeric_limits<int>::max();
  std::vector<int> row(n);
  for (std::size_t i = 0; i < n; ++i) {
    // Every row holds its own zero distance, always the smallest, so each row's median is the same order
    // statistic of its distances to the others and the rows compare fairly.
    std::copy_n(distances.begin() + static_cast<std::ptrdiff_t>(i * n), n, row.begin());
    auto middle = row.begin() + static_cast<std::ptrdiff_t>((n - 1) / 2);
    std::nth_element(row.begin(), middle, row.end());
    if (*middle < best_median) {
      best_median = *middle;
      best = i;
    }
  }
  return best;
}

std::vector<C1FeatureFeature> matchNearestDescriptors(const cv::Mat& query,
                                                      const std::vector<FeatureIndex>& query_features,
                                                      const cv::Mat& train,
                                                      const std::vector<FeatureIndex>& train_features,
                                                      int bytes, int max_distance, double ratio) {
  constexpr int kUnclaimed = -1;
  constexpr int kNoDistance = std::numeric_limits<int>::max();
  std::vector<int> claim(static_cast<std::size_t>(train.rows), kUnclaimed);
  std::vector<C1FeatureFeature> matches;
  for (const FeatureIndex f : query_features) {
    const std::uint8_t* descriptor = query.ptr<std::uint8_t>(static_cast<int>(f));
    int best = kNoDistance, second = kNoDistance;
    FeatureIndex best_feature = 0;
    for (const FeatureIndex g : train_features) {
      const int d = hammingDistance(descriptor, train.ptr<std::uint8_t>(static_cast<int>(g)), bytes);
      if (d < best) {
        second = best;
        best = d;
        best_feature = g;
      } else if (d < second) {
        second = d;
      }
    }
    if (best > max_distance) continue;
    if (second != kNoDistance && best >= ratio * second) continue;
    const C1FeatureFeature match{f, best_feature, static_cast<float>(best)};
    int& claimed = claim[best_feature];
    if (claimed == kUnclaimed) {
      claimed = static_cast<int>(matches.size());
      matches.push_back(match);
    } else if (match.descriptor_distance < matches[static_cast<std::size_t>(claimed)].descriptor_distance) {
      matches[static_cast<std::size_t>(claimed)] = match;
    }
  }
  return matches;
}

}  // namespace modslam
