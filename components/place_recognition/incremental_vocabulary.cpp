#include "components/place_recognition/incremental_vocabulary.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <stdexcept>

#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"

namespace modslam {

namespace {

using Bits = std::array<std::uint64_t, 4>;

constexpr int kLloydIterations = 5;

int distance(const Bits& a, const Bits& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

// Index of the nearest of `centres` (ties: the smaller index).
std::size_t nearestCentre(const Bits& bits, const std::vector<Bits>& centres) {
  std::size_t best = 0;
  int best_distance = distance(bits, centres[0]);
  for (std::size_t c = 1; c < centres.size(); ++c) {
    const int d = distance(bits, centres[c]);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

// Bitwise majority of `members` (ties: 0).
Bits median(const std::vector<Bits>& bits, const std::vector<std::size_t>& members) {
  std::array<int, 256> ones{};
  for (const std::size_t m : members)
    for (int b = 0; b < 256; ++b)
      ones[b] += static_cast<int>((bits[m][b / 64] >> (b % 64)) & 1u);
  Bits out{};
  for (int b = 0; b < 256; ++b)
    if (2 * ones[b] > static_cast<int>(members.size())) out[b / 64] |= std::uint64_t{1} << (b % 64);
  return out;
}

// k-means++ seeds: distinct descriptors of `bits`, each drawn with a probability proportional to its squared
// distance to the nearest seed so far. Fewer than k when fewer distinct descriptors exist.
std::vector<Bits> seeds(const std::vector<Bits>& bits, int k, std::mt19937& rng) {
  std::vector<Bits> out{bits[rng() % bits.size()]};
  std::vector<std::uint64_t> weight(bits.size());
  for (std::size_t i = 0; i < bits.size(); ++i)
    weight[i] = static_cast<std::uint64_t>(distance(bits[i], out[0]) * distance(bits[i], out[0]));
  while (static_cast<int>(out.size()) < k) {
    std::uint64_t total = 0;
    for (const std::uint64_t w : weight)
      total += w;
    if (total == 0) break;
    std::uint64_t pick = ((std::uint64_t{rng()} << 32) | rng()) % total;
    std::size_t chosen = 0;
    while (pick >= weight[chosen])  // stops at a weight > pick, so never at a seed already taken
      pick -= weight[chosen++];
    out.push_back(bits[chosen]);
    for (std::size_t i = 0; i < bits.size(); ++i) {
      const int d = distance(bits[i], out.back());
      weight[i] = std::min(weight[i], static_cast<std::uint64_t>(d * d));
    }
  }
  return out;
}

IncrementalVocabulary::Options readOptions(Parameters& p) {
  const IncrementalVocabulary::Options defaults;
  return IncrementalVocabulary::Options{p.get<int>("new_word_distance", defaults.new_word_distance),
                                        p.get<int>("branching", defaults.branching),
                                        p.get<int>("leaf_size", defaults.leaf_size),
                                        p.get<int>("max_checks", defaults.max_checks)};
}

// The key of the first invalid option and what it must be, or an empty key.
std::pair<std::string, std::string> invalidOption(const IncrementalVocabulary::Options& o) {
  if (o.new_word_distance < 0 || o.new_word_distance > 255) return {"new_word_distance", "be in [0, 255]"};
  if (o.branching < 2 || o.branching > 64) return {"branching", "be in [2, 64]"};
  if (o.leaf_size < o.branching) return {"leaf_size", "be at least branching"};
  if (o.max_checks < 1) return {"max_checks", "be at least 1"};
  return {};
}

}  // namespace

IncrementalVocabulary::IncrementalVocabulary(const Options& options) : options_(options), nodes_(1) {
  if (const auto [key, rule] = invalidOption(options_); !key.empty())
    throw ConfigError("incremental_vocabulary." + key + ": must " + rule);
}

IncrementalVocabulary::IncrementalVocabulary(Parameters& parameters)
    : IncrementalVocabulary([&parameters] {
        Options options = readOptions(parameters);
        if (const auto [key, rule] = invalidOption(options); !key.empty())
          throw ConfigError(parameters.keyPath(key) + ": must " + rule);
        return options;
      }()) {}

void IncrementalVocabulary::checkInput(const FeatureSet& features) const {
  if (features.descriptor_kind != kOrbDescriptorKind)
    throw std::invalid_argument("incremental_vocabulary: descriptors are '" + features.descriptor_kind.name +
                                "', expected '" + kOrbDescriptorKind.name + "'");
  const cv::Mat& d = features.descriptors;
  if (d.rows != static_cast<int>(features.size()) ||
      (d.rows > 0 && (d.type() != CV_8UC1 || d.cols != kOrbDescriptorBytes)))
    throw std::invalid_argument(
        "incremental_vocabulary: expected one 32-byte CV_8UC1 descriptor row per keypoint");
}

std::uint32_t IncrementalVocabulary::nearest(const Bits& query, std::vector<Queued>& queue) const {
  const auto later = [](const Queued& a, const Queued& b) {
    return a.distance != b.distance ? a.distance > b.distance : a.node > b.node;
  };
  std::uint32_t best = kNone;
  int best_distance = options_.new_word_distance + 1;
  int checks = 0;
  queue.clear();
  std::uint32_t node = 0;
  for (;;) {
    // Descend from `node` to a leaf along the nearest centroids (ties: the first child), queuing the others.
    while (!nodes_[node].children.empty()) {
      const std::vector<std::uint32_t>& children = nodes_[node].children;
      std::uint32_t next = children[0];
      int next_distance = distance(query, nodes_[next].centroid);
      for (std::size_t c = 1; c < children.size(); ++c) {
        int d = distance(query, nodes_[children[c]].centroid);
        std::uint32_t other = children[c];
        if (d < next_distance) {
          std::swap(d, next_distance);
          std::swap(other, next);
        }
        queue.push_back({d, other});
        std::push_heap(queue.begin(), queue.end(), later);
      }
      node = next;
    }
    const Node& leaf = nodes_[node];
    for (std::size_t i = 0; i < leaf.words.size(); ++i) {
      const int d = distance(query, leaf.bits[i]);
      if (d < best_distance || (d == best_distance && leaf.words[i] < best)) {
        best_distance = d;
        best = leaf.words[i];
      }
    }
    checks += static_cast<int>(leaf.words.size());
    // Words are distinct, so nothing beats distance 0.
    if (queue.empty() || checks >= options_.max_checks || best_distance == 0) return best;
    std::pop_heap(queue.begin(), queue.end(), later);
    node = queue.back().node;
    queue.pop_back();
  }
}

void IncrementalVocabulary::insert(const Bits& word) {
  const auto id = static_cast<std::uint32_t>(document_frequency_.size());
  document_frequency_.push_back(0);
  std::uint32_t node = 0;
  while (!nodes_[node].children.empty()) {
    std::uint32_t next = nodes_[node].children[0];
    int next_distance = distance(word, nodes_[next].centroid);
    for (const std::uint32_t child : nodes_[node].children) {
      const int d = distance(word, nodes_[child].centroid);
      if (d < next_distance) {
        next = child;
        next_distance = d;
      }
    }
    node = next;
  }
  nodes_[node].words.push_back(id);
  nodes_[node].bits.push_back(word);
  if (nodes_[node].words.size() > static_cast<std::size_t>(options_.leaf_size)) split(node);
}

void IncrementalVocabulary::split(std::uint32_t leaf) {
  const std::vector<Bits>& bits = nodes_[leaf].bits;
  std::mt19937 rng(leaf);
  std::vector<Bits> centres = seeds(bits, options_.branching, rng);
  if (centres.size() < 2) return;  // identical descriptors only (new_word_distance 0): keep one leaf
  std::vector<std::vector<std::size_t>> members(centres.size());
  const auto assign = [&] {
    for (auto& m : members)
      m.clear();
    for (std::size_t i = 0; i < bits.size(); ++i)
      members[nearestCentre(bits[i], centres)].push_back(i);
  };
  const std::vector<Bits> seeded = centres;
  for (int iteration = 0; iteration < kLloydIterations; ++iteration) {
    assign();
    for (std::size_t c = 0; c < centres.size(); ++c)
      if (!members[c].empty()) centres[c] = median(bits, members[c]);
  }
  assign();
  // Distinct seeds each attract at least themselves, so falling back to them always splits the leaf.
  if (std::count_if(members.begin(), members.end(), [](const auto& m) { return !m.empty(); }) < 2) {
    centres = seeded;
    assign();
  }
  // Empty clusters are nobody's nearest centroid: leaving them out changes no word's path.
  std::vector<Node> children;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (members[c].empty()) continue;
    Node child;
    child.centroid = centres[c];
    for (const std::size_t i : members[c]) {
      child.words.push_back(nodes_[leaf].words[i]);
      child.bits.push_back(bits[i]);
    }
    children.push_back(std::move(child));
  }
  Node& parent = nodes_[leaf];
  parent.words.clear();
  parent.words.shrink_to_fit();
  parent.bits.clear();
  parent.bits.shrink_to_fit();
  for (Node& child : children) {
    nodes_[leaf].children.push_back(static_cast<std::uint32_t>(nodes_.size()));
    nodes_.push_back(std::move(child));
  }
}

FeatureSet IncrementalVocabulary::extract(const FeatureSet& features) {
  checkInput(features);
  FeatureSet out = features;
  out.words.assign(features.size(), WordId());
  std::vector<Queued> queue;
  std::shared_lock lock(mutex_);
  for (int i = 0; i < features.descriptors.rows; ++i) {
    Bits query;
    std::memcpy(query.data(), features.descriptors.ptr<std::uint8_t>(i), kOrbDescriptorBytes);
    const std::uint32_t w = nearest(query, queue);
    if (w != kNone) out.words[i] = WordId(w);
  }
  return out;
}

FeatureSet IncrementalVocabulary::learn(const FeatureSet& features) {
  checkInput(features);
  FeatureSet out = features;
  out.words.resize(features.size());
  std::vector<std::uint32_t> seen(features.size());
  std::vector<Queued> queue;
  std::unique_lock lock(mutex_);
  for (int i = 0; i < features.descriptors.rows; ++i) {
    Bits query;
    std::memcpy(query.data(), features.descriptors.ptr<std::uint8_t>(i), kOrbDescriptorBytes);
    std::uint32_t w = nearest(query, queue);
    if (w == kNone) {
      w = static_cast<std::uint32_t>(document_frequency_.size());
      insert(query);
    }
    out.words[i] = WordId(w);
    seen[i] = w;
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (const std::uint32_t w : seen)
    ++document_frequency_[w];
  ++documents_;
  return out;
}

BowVector IncrementalVocabulary::bagOfWords(const FeatureSet& with_words) const {
  std::shared_lock lock(mutex_);
  std::vector<std::uint32_t> words;
  words.reserve(with_words.words.size());
  for (const WordId w : with_words.words) {
    if (!w.valid()) continue;
    if (w.value >= document_frequency_.size())
      throw std::invalid_argument("incremental_vocabulary: word " + std::to_string(w.value) +
                                  " is unknown (" + std::to_string(document_frequency_.size()) + " words)");
    words.push_back(static_cast<std::uint32_t>(w.value));
  }
  // Every word has n_w >= 1: learn() creates it and counts its set before releasing the lock.
  return tfIdfBag(std::move(words),
                  [&](std::uint32_t w) { return std::log(double(documents_) / document_frequency_[w]); });
}

double IncrementalVocabulary::idf(WordId word) const {
  std::shared_lock lock(mutex_);
  if (!word.valid() || word.value >= document_frequency_.size())
    throw std::invalid_argument("incremental_vocabulary: word " + std::to_string(word.value) + " is unknown");
  return std::log(double(documents_) / document_frequency_[word.value]);
}

std::size_t IncrementalVocabulary::wordCount() const {
  std::shared_lock lock(mutex_);
  return document_frequency_.size();
}

std::size_t IncrementalVocabulary::documentCount() const {
  std::shared_lock lock(mutex_);
  return documents_;
}

std::string IncrementalVocabulary::description() const {
  std::shared_lock lock(mutex_);
  return "incremental_vocabulary: " + std::to_string(document_frequency_.size()) + " words from " +
         std::to_string(documents_) + " feature sets, new_word_distance " +
         std::to_string(options_.new_word_distance) + ", tree of " + std::to_string(nodes_.size()) +
         " nodes (branching " + std::to_string(options_.branching) + ", leaf_size " +
         std::to_string(options_.leaf_size) + "), " + std::to_string(options_.max_checks) +
         " checks per query";
}

void IncrementalVocabulary::registerWith(ComponentRegistry& registry) {
  registry.add<VisualVocabulary, IncrementalVocabulary>(
      "incremental_vocabulary",
      "F (visual words): vocabulary grown from the keyframes (RTAB-Map-like, no file), tf-idf, L1 score");
}

}  // namespace modslam
