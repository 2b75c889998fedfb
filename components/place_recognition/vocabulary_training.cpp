#include "components/place_recognition/vocabulary_training.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <random>
#include <stdexcept>

#include "core/entities/descriptor.hpp"

namespace modslam {

namespace {

// The training descriptors, `bytes` each, contiguous.
struct Pool {
  std::vector<std::uint8_t> data;
  int bytes = 0;
  const std::uint8_t* operator[](std::size_t i) const { return data.data() + i * std::size_t(bytes); }
  std::size_t size() const { return bytes == 0 ? 0 : data.size() / std::size_t(bytes); }
  bool same(std::size_t a, std::size_t b) const { return std::memcmp((*this)[a], (*this)[b], bytes) == 0; }
};

using Descriptor = std::vector<std::uint8_t>;

// Uniform in [0, 1) from the generator's raw output (53 bits), identical on every standard library.
double uniform(std::mt19937_64& rng) {
  return double(rng() >> 11) * 0x1.0p-53;
}

// Per-bit majority of many descriptors. Each byte is spread into eight one-byte lanes of a 64-bit word
// (spread[b] has lane i = bit i of b), so adding a descriptor costs one addition per byte instead of eight;
// the lanes are flushed into wide counters before they can overflow.
class MajorityCounter {
 public:
  explicit MajorityCounter(int bytes) : lanes_(std::size_t(bytes), 0), counts_(std::size_t(bytes) * 8, 0) {}
  void add(const std::uint8_t* bytes) {
    for (std::size_t j = 0; j < lanes_.size(); ++j)
      lanes_[j] += spread()[bytes[j]];
    if (++pending_ == 255) flush();
    ++total_;
  }
  std::size_t size() const { return total_; }
  Descriptor majority() {
    flush();
    Descriptor out(lanes_.size(), 0);
    for (std::size_t bit = 0; bit < counts_.size(); ++bit)
      if (2 * std::size_t(counts_[bit]) > total_) out[bit / 8] |= std::uint8_t(1u << (bit % 8));
    return out;
  }

 private:
  static const std::array<std::uint64_t, 256>& spread() {
    static const std::array<std::uint64_t, 256> table = [] {
      std::array<std::uint64_t, 256> t{};
      for (int b = 0; b < 256; ++b)
        for (int i = 0; i < 8; ++i)
          if (b & (1 << i)) t[b] |= std::uint64_t(1) << (8 * i);
      return t;
    }();
    return table;
  }
  void flush() {
    for (std::size_t j = 0; j < lanes_.size(); ++j) {
      for (int i = 0; i < 8; ++i)
        counts_[8 * j + i] += std::uint32_t((lanes_[j] >> (8 * i)) & 0xff);
      lanes_[j] = 0;
    }
    pending_ = 0;
  }

  std::vector<std::uint64_t> lanes_;
  std::vector<std::uint32_t> counts_;
  int pending_ = 0;
  std::size_t total_ = 0;
};

// k-means++ seeding then Lloyd iterations over `members` (indices into `pool`); returns the non-empty
// clusters' centroids and members.
void kMeans(const Pool& pool, const std::vector<std::uint32_t>& members, int k, int max_iterations,
            std::mt19937_64& rng, std::vector<Descriptor>& centres,
            std::vector<std::vector<std::uint32_t>>& clusters) {
  const int bytes = pool.bytes;
  const auto copy = [&](std::uint32_t i) { return Descriptor(pool[i], pool[i] + bytes); };
  const std::size_t n = members.size();
  centres.clear();
  centres.push_back(copy(members[rng() % n]));
  std::vector<double> nearest_squared(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = hammingDistance(pool[members[i]], centres[0].data(), bytes);
    nearest_squared[i] = d * d;
  }
  while (int(centres.size()) < k) {
    double sum = 0;
    for (const double d2 : nearest_squared)
      sum += d2;
    if (sum == 0) break;  // fewer distinct descriptors than k
    const double target = uniform(rng) * sum;
    double running = 0;
    std::size_t chosen = n - 1;
    for (std::size_t i = 0; i < n; ++i) {
      running += nearest_squared[i];
      if (running > target) {
        chosen = i;
        break;
      }
    }
    centres.push_back(copy(members[chosen]));
    for (std::size_t i = 0; i < n; ++i) {
      const double d = hammingDistance(pool[members[i]], centres.back().data(), bytes);
      nearest_squared[i] = std::min(nearest_squared[i], d * d);
    }
  }

  std::vector<int> assignment(n, -1);
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t* d = pool[members[i]];
      int best = 0;
      int best_distance = std::numeric_limits<int>::max();
      for (std::size_t c = 0; c < centres.size(); ++c) {
        const int dc = hammingDistance(d, centres[c].data(), bytes);
        if (dc < best_distance) {
          best_distance = dc;
          best = int(c);
        }
      }
      if (assignment[i] != best) {
        assignment[i] = best;
        changed = true;
      }
    }
    if (!changed) break;
    std::vector<MajorityCounter> counters(centres.size(), MajorityCounter(bytes));
    for (std::size_t i = 0; i < n; ++i)
      counters[assignment[i]].add(pool[members[i]]);
    for (std::size_t c = 0; c < centres.size(); ++c)
      if (counters[c].size() > 0) centres[c] = counters[c].majority();  // an empty cluster keeps its centre
  }

  std::vector<std::vector<std::uint32_t>> all(centres.size());
  for (std::size_t i = 0; i < n; ++i)
    all[assignment[i]].push_back(members[i]);
  std::vector<Descriptor> kept;
  clusters.clear();
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (all[c].empty()) continue;
    kept.push_back(std::move(centres[c]));
    clusters.push_back(std::move(all[c]));
  }
  centres = std::move(kept);
}

VocabularyNode makeNode(std::uint32_t parent, Descriptor descriptor) {
  VocabularyNode node;
  node.parent = parent;
  node.descriptor = std::move(descriptor);
  return node;
}

}  // namespace

HierarchicalVocabulary trainVocabulary(const std::vector<cv::Mat>& image_descriptors,
                                       const VocabularyTrainingOptions& options, const std::string& source) {
  if (options.k < 2) throw std::invalid_argument("vocabulary training: k must be at least 2");
  if (options.levels < 1) throw std::invalid_argument("vocabulary training: levels must be at least 1");
  if (options.max_iterations < 1)
    throw std::invalid_argument("vocabulary training: max_iterations must be at least 1");
  Pool pool;
  for (std::size_t image = 0; image < image_descriptors.size(); ++image) {
    const cv::Mat& d = image_descriptors[image];
    if (d.empty()) continue;
    if (pool.bytes == 0) pool.bytes = d.cols;  // the first image tells the length
    if (d.type() != CV_8UC1 || d.cols != pool.bytes)
      throw std::invalid_argument("vocabulary training: descriptors of image " + std::to_string(image) +
                                  " are not " + std::to_string(pool.bytes) +
                                  "-byte CV_8UC1 rows (as the first image's)");
    for (int r = 0; r < d.rows; ++r)
      pool.data.insert(pool.data.end(), d.ptr<std::uint8_t>(r), d.ptr<std::uint8_t>(r) + pool.bytes);
  }
  if (pool.size() == 0) throw std::invalid_argument("vocabulary training: no descriptors");

  std::mt19937_64 rng(options.seed);
  std::vector<VocabularyNode> nodes(1);  // the root
  struct Pending {
    std::uint32_t node;
    int depth;
    std::vector<std::uint32_t> members;
  };
  std::deque<Pending> queue;
  {
    std::vector<std::uint32_t> all(pool.size());
    for (std::size_t i = 0; i < pool.size(); ++i)
      all[i] = static_cast<std::uint32_t>(i);
    queue.push_back(Pending{0, 0, std::move(all)});
  }
  std::vector<Descriptor> centres;
  std::vector<std::vector<std::uint32_t>> clusters;
  while (!queue.empty()) {
    Pending current = std::move(queue.front());
    queue.pop_front();
    kMeans(pool, current.members, options.k, options.max_iterations, rng, centres, clusters);
    const bool children_are_leaves = current.depth + 1 == options.levels;
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const auto id = static_cast<std::uint32_t>(nodes.size());
      nodes.push_back(makeNode(current.node, std::move(centres[c])));
      std::vector<std::uint32_t>& members = clusters[c];
      const bool one_distinct = std::all_of(members.begin(), members.end(),
                                            [&](std::uint32_t m) { return pool.same(m, members[0]); });
      if (children_are_leaves || one_distinct)
        nodes.back().leaf = true;
      else
        queue.push_back(Pending{id, current.depth + 1, std::move(members)});
    }
  }
  // The root's k-means always yields a child, so the tree has at least one word.
  const HierarchicalVocabulary unweighted(options.k, options.levels, nodes, source);

  std::vector<std::uint32_t> documents(unweighted.wordCount(), 0);
  std::vector<std::uint64_t> seen;
  std::size_t images = 0;
  for (const cv::Mat& d : image_descriptors) {
    if (d.empty()) continue;
    ++images;
    seen.clear();
    for (int r = 0; r < d.rows; ++r)
      seen.push_back(unweighted.quantise(d.ptr<std::uint8_t>(r)).value);
    std::sort(seen.begin(), seen.end());
    seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
    for (const std::uint64_t w : seen)
      ++documents[w];
  }
  std::uint32_t word = 0;
  for (VocabularyNode& node : nodes)
    if (node.leaf) node.weight = std::log(double(images) / std::max<std::uint32_t>(documents[word++], 1));
  return HierarchicalVocabulary(options.k, options.levels, std::move(nodes), source);
}

}  // namespace modslam
