#include "components/place_recognition/incremental_vocabulary.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"
#include "core/entities/descriptor.hpp"
#include "core/serialisation/blob.hpp"

namespace modslam {

struct IncrementalVocabulary::Node {
  std::vector<std::uint8_t> centroid;
  std::vector<std::uint32_t> children;    // internal node: child node ids (empty for a leaf)
  std::vector<std::uint32_t> words;       // leaf: word ids
  std::vector<std::uint8_t> descriptors;  // leaf: their descriptors, `bytes` each, in the same order
};

struct IncrementalVocabulary::Words {
  std::optional<DescriptorKind> kind;  // fixed by the first feature set learnt
  int bytes = 0;
  int new_word_bits = 0;  // new_word_distance in bits of `kind`
  std::vector<std::shared_ptr<const Node>> nodes{std::make_shared<const Node>()};  // [0]: the root
  // One per word id ever made: the learnt feature sets holding it; 0 for a word forgotten (not in the index).
  std::vector<std::uint32_t> document_frequency;
  std::uint64_t documents = 0;
  std::size_t live_words = 0;  // words in the index: those with a document frequency above 0
};

namespace {

using Node = IncrementalVocabulary::Node;
using Words = IncrementalVocabulary::Words;

constexpr std::uint32_t kNone = 0xffffffffu;
constexpr int kLloydIterations = 5;

struct Queued {
  int distance;  // from the query to the node's centroid
  std::uint32_t node;
};

// A leaf's (or split's) descriptors as rows of `bytes` bytes.
struct Rows {
  const std::vector<std::uint8_t>& data;
  int bytes;
  std::size_t size() const { return data.size() / std::size_t(bytes); }
  const std::uint8_t* operator[](std::size_t i) const { return data.data() + i * std::size_t(bytes); }
};

// Index of the nearest of `centres` (ties: the smaller index).
std::size_t nearestCentre(const std::uint8_t* descriptor,
                          const std::vector<std::vector<std::uint8_t>>& centres, int bytes) {
  std::size_t best = 0;
  int best_distance = hammingDistance(descriptor, centres[0].data(), bytes);
  for (std::size_t c = 1; c < centres.size(); ++c) {
    const int d = hammingDistance(descriptor, centres[c].data(), bytes);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

// Bitwise majority of `members` (ties: 0); padding bits are 0 in every row, so they stay 0.
std::vector<std::uint8_t> median(const Rows& rows, const std::vector<std::size_t>& members) {
  std::vector<int> ones(std::size_t(rows.bytes) * 8, 0);
  for (const std::size_t m : members)
    for (std::size_t b = 0; b < ones.size(); ++b)
      ones[b] += (rows[m][b / 8] >> (b % 8)) & 1u;
  std::vector<std::uint8_t> out(std::size_t(rows.bytes), 0);
  for (std::size_t b = 0; b < ones.size(); ++b)
    if (2 * ones[b] > static_cast<int>(members.size())) out[b / 8] |= std::uint8_t(1u << (b % 8));
  return out;
}

// k-means++ seeds: distinct descriptors of `rows`, each drawn with a probability proportional to its squared
// distance to the nearest seed so far. Fewer than k when fewer distinct descriptors exist.
std::vector<std::vector<std::uint8_t>> seeds(const Rows& rows, int k, std::mt19937& rng) {
  const auto row = [&](std::size_t i) { return std::vector<std::uint8_t>(rows[i], rows[i] + rows.bytes); };
  std::vector<std::vector<std::uint8_t>> out{row(rng() % rows.size())};
  std::vector<std::uint64_t> weight(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int d = hammingDistance(rows[i], out[0].data(), rows.bytes);
    weight[i] = static_cast<std::uint64_t>(d * d);
  }
  while (static_cast<int>(out.size()) < k) {
    std::uint64_t total = 0;
    for (const std::uint64_t w : weight)
      total += w;
    if (total == 0) break;
    std::uint64_t pick = ((std::uint64_t{rng()} << 32) | rng()) % total;
    std::size_t chosen = 0;
    while (pick >= weight[chosen])  // stops at a weight > pick, so never at a seed already taken
      pick -= weight[chosen++];
    out.push_back(row(chosen));
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const int d = hammingDistance(rows[i], out.back().data(), rows.bytes);
      weight[i] = std::min(weight[i], static_cast<std::uint64_t>(d * d));
    }
  }
  return out;
}

IncrementalVocabulary::Options readOptions(Parameters& p) {
  const IncrementalVocabulary::Options defaults;
  return IncrementalVocabulary::Options{p.get<double>("new_word_distance", defaults.new_word_distance),
                                        p.get<int>("branching", defaults.branching),
                                        p.get<int>("leaf_size", defaults.leaf_size),
                                        p.get<int>("max_checks", defaults.max_checks)};
}

// The key of the first invalid option and what it must be, or an empty key.
std::pair<std::string, std::string> invalidOption(const IncrementalVocabulary::Options& o) {
  if (!(o.new_word_distance > 0 && o.new_word_distance <= 1))
    return {"new_word_distance", "be a fraction of the descriptor bits in (0, 1]"};
  if (o.branching < 2 || o.branching > 64) return {"branching", "be in [2, 64]"};
  if (o.leaf_size < o.branching) return {"leaf_size", "be at least branching"};
  if (o.max_checks < 1) return {"max_checks", "be at least 1"};
  return {};
}

// Descriptors `words` can quantise: binary, one row per keypoint, of the kind learnt (any before that).
void checkInput(const Words& words, const FeatureSet& features) {
  const DescriptorKind& kind = features.descriptor_kind;
  if (const std::string refusal = binaryDescriptorRefusal("incremental_vocabulary", kind); !refusal.empty())
    throw std::invalid_argument(refusal);
  if (words.kind && kind != *words.kind)
    throw std::invalid_argument("incremental_vocabulary: descriptors are " + describe(kind) +
                                ", the vocabulary's words are " + describe(*words.kind));
  const cv::Mat& d = features.descriptors;
  if (d.rows != static_cast<int>(features.size()) ||
      (d.rows > 0 && (d.type() != CV_8UC1 || d.cols != kind.bytes())))
    throw std::invalid_argument("incremental_vocabulary: expected one " + std::to_string(kind.bytes()) +
                                "-byte CV_8UC1 descriptor row per keypoint");
}

// Nearest word within new_word_bits (kNone if none found). `queue` is scratch.
std::uint32_t nearest(const Words& words, int max_checks, const std::uint8_t* query,
                      std::vector<Queued>& queue) {
  const auto later = [](const Queued& a, const Queued& b) {
    return a.distance != b.distance ? a.distance > b.distance : a.node > b.node;
  };
  const int bytes = words.bytes;
  std::uint32_t best = kNone;
  int best_distance = words.new_word_bits + 1;
  int checks = 0;
  queue.clear();
  std::uint32_t node = 0;
  for (;;) {
    // Descend from `node` to a leaf along the nearest centroids (ties: the first child), queuing the others.
    while (!words.nodes[node]->children.empty()) {
      const std::vector<std::uint32_t>& children = words.nodes[node]->children;
      std::uint32_t next = children[0];
      int next_distance = hammingDistance(query, words.nodes[next]->centroid.data(), bytes);
      for (std::size_t c = 1; c < children.size(); ++c) {
        int d = hammingDistance(query, words.nodes[children[c]]->centroid.data(), bytes);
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
    const Node& leaf = *words.nodes[node];
    const Rows rows{leaf.descriptors, bytes};
    for (std::size_t i = 0; i < leaf.words.size(); ++i) {
      const int d = hammingDistance(query, rows[i], bytes);
      if (d < best_distance || (d == best_distance && leaf.words[i] < best)) {
        best_distance = d;
        best = leaf.words[i];
      }
    }
    checks += static_cast<int>(leaf.words.size());
    // Words are distinct, so nothing beats distance 0.
    if (queue.empty() || checks >= max_checks || best_distance == 0) return best;
    std::pop_heap(queue.begin(), queue.end(), later);
    node = queue.back().node;
    queue.pop_back();
  }
}

FeatureSet quantise(const Words& words, int max_checks, const FeatureSet& features) {
  checkInput(words, features);
  FeatureSet out = features;
  out.words.assign(features.size(), WordId());
  if (!words.kind) return out;  // nothing learnt: no words
  std::vector<Queued> queue;
  for (int i = 0; i < features.descriptors.rows; ++i) {
    const std::uint32_t w = nearest(words, max_checks, features.descriptors.ptr<std::uint8_t>(i), queue);
    if (w != kNone) out.words[i] = WordId(w);
  }
  return out;
}

BowVector bag(const Words& vocabulary, const FeatureSet& with_words) {
  std::vector<std::uint32_t> words;
  words.reserve(with_words.words.size());
  const std::size_t count = vocabulary.document_frequency.size();
  for (const WordId w : with_words.words) {
    if (!w.valid()) continue;
    if (w.value >= count)
      throw std::invalid_argument("incremental_vocabulary: word " + std::to_string(w.value) +
                                  " is unknown (" + std::to_string(count) + " words)");
    words.push_back(static_cast<std::uint32_t>(w.value));
  }
  // A word in the index has n_w >= 1 (learn() counts its set before a version can see it); a forgotten
  // word (n_w = 0) weighs nothing, as a word outside the vocabulary.
  return tfIdfBag(std::move(words), [&](std::uint32_t w) {
    const std::uint32_t n = vocabulary.document_frequency[w];
    return n == 0 ? 0.0 : std::log(double(vocabulary.documents) / n);
  });
}

constexpr const char* kContentsFormat = "modslam incremental_vocabulary 1";

// The words and their index as bytes (restore() reads them back): the kind, the document frequencies and
// every node as it is, so that a restored vocabulary quantises, learns and splits exactly as this one would.
std::vector<std::uint8_t> serialise(const Words& words) {
  BlobWriter blob(64 + words.document_frequency.size() * 4 + words.live_words * (words.bytes + 8));
  blob.putString(kContentsFormat);
  blob.put(static_cast<std::uint8_t>(words.kind.has_value()));
  if (words.kind) {
    blob.putString(words.kind->name);
    blob.put(static_cast<std::int32_t>(words.kind->bits));
    blob.put(static_cast<std::int32_t>(words.kind->metric));
  }
  blob.put(static_cast<std::int32_t>(words.new_word_bits));
  blob.put(words.documents);
  blob.putVector(words.document_frequency);
  blob.put(static_cast<std::uint64_t>(words.nodes.size()));
  for (const auto& node : words.nodes) {
    blob.putVector(node->centroid);
    blob.putVector(node->children);
    blob.putVector(node->words);
    blob.putVector(node->descriptors);
  }
  return std::move(blob.bytes());
}

// An immutable copy of the words at one time: shares the index nodes, owns the document frequencies.
class IncrementalVersion : public VocabularyVersion {
 public:
  IncrementalVersion(const Words& words, int max_checks) : words_(words), max_checks_(max_checks) {}
  FeatureSet quantise(const FeatureSet& features) const override {
    return modslam::quantise(words_, max_checks_, features);
  }
  BowVector bagOfWords(const FeatureSet& with_words) const override { return bag(words_, with_words); }
  std::size_t wordCount() const override { return words_.live_words; }
  std::vector<std::uint8_t> contents() const override { return serialise(words_); }

 private:
  const Words words_;
  const int max_checks_;
};

}  // namespace

IncrementalVocabulary::IncrementalVocabulary(const Options& options)
    : options_(options), words_(std::make_unique<Words>()), owned_(1) {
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

IncrementalVocabulary::~IncrementalVocabulary() = default;

std::string IncrementalVocabulary::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("incremental_vocabulary", kind);
}

IncrementalVocabulary::Node& IncrementalVocabulary::writableNode(std::uint32_t id) {
  if (!owned_[id]) {
    owned_[id] = std::make_shared<Node>(*words_->nodes[id]);
    words_->nodes[id] = owned_[id];
  }
  return *owned_[id];
}

void IncrementalVocabulary::fixKind(const FeatureSet& features) {
  if (words_->kind) return;
  words_->kind = features.descriptor_kind;
  words_->bytes = features.descriptor_kind.bytes();
  words_->new_word_bits = distanceInBits(options_.new_word_distance, features.descriptor_kind);
}

void IncrementalVocabulary::insert(std::uint32_t id, const std::uint8_t* descriptor) {
  const int bytes = words_->bytes;
  if (id >= words_->document_frequency.size()) {
    words_->document_frequency.resize(id + 1, 0);
    leaf_of_.resize(id + 1, kNone);
  }
  ++words_->live_words;
  std::uint32_t node = 0;
  while (!words_->nodes[node]->children.empty()) {
    const std::vector<std::uint32_t>& children = words_->nodes[node]->children;
    std::uint32_t next = children[0];
    int next_distance = hammingDistance(descriptor, words_->nodes[next]->centroid.data(), bytes);
    for (const std::uint32_t child : children) {
      const int d = hammingDistance(descriptor, words_->nodes[child]->centroid.data(), bytes);
      if (d < next_distance) {
        next = child;
        next_distance = d;
      }
    }
    node = next;
  }
  Node& leaf = writableNode(node);
  leaf.words.push_back(id);
  leaf.descriptors.insert(leaf.descriptors.end(), descriptor, descriptor + bytes);
  leaf_of_[id] = node;
  if (leaf.words.size() > static_cast<std::size_t>(options_.leaf_size)) split(node);
}

void IncrementalVocabulary::remove(std::uint32_t id) {
  Node& leaf = writableNode(leaf_of_[id]);
  const auto at = std::find(leaf.words.begin(), leaf.words.end(), id);
  const auto row = static_cast<std::ptrdiff_t>(at - leaf.words.begin()) * words_->bytes;
  leaf.words.erase(at);
  leaf.descriptors.erase(leaf.descriptors.begin() + row, leaf.descriptors.begin() + row + words_->bytes);
  leaf_of_[id] = kNone;
  --words_->live_words;
}

void IncrementalVocabulary::split(std::uint32_t leaf) {
  Node& parent = writableNode(leaf);
  const int bytes = words_->bytes;
  const Rows rows{parent.descriptors, bytes};
  std::mt19937 rng(leaf);
  std::vector<std::vector<std::uint8_t>> centres = seeds(rows, options_.branching, rng);
  if (centres.size() < 2) return;  // identical descriptors only: keep one leaf
  std::vector<std::vector<std::size_t>> members(centres.size());
  const auto assign = [&] {
    for (auto& m : members)
      m.clear();
    for (std::size_t i = 0; i < rows.size(); ++i)
      members[nearestCentre(rows[i], centres, bytes)].push_back(i);
  };
  const auto seeded = centres;
  for (int iteration = 0; iteration < kLloydIterations; ++iteration) {
    assign();
    for (std::size_t c = 0; c < centres.size(); ++c)
      if (!members[c].empty()) centres[c] = median(rows, members[c]);
  }
  assign();
  // Distinct seeds each attract at least themselves, so falling back to them always splits the leaf.
  if (std::count_if(members.begin(), members.end(), [](const auto& m) { return !m.empty(); }) < 2) {
    centres = seeded;
    assign();
  }
  // Empty clusters are nobody's nearest centroid: leaving them out changes no word's path.
  std::vector<std::shared_ptr<Node>> children;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (members[c].empty()) continue;
    auto child = std::make_shared<Node>();
    child->centroid = centres[c];
    for (const std::size_t i : members[c]) {
      child->words.push_back(parent.words[i]);
      child->descriptors.insert(child->descriptors.end(), rows[i], rows[i] + bytes);
    }
    children.push_back(std::move(child));
  }
  parent.words.clear();
  parent.words.shrink_to_fit();
  parent.descriptors.clear();
  parent.descriptors.shrink_to_fit();
  for (std::shared_ptr<Node>& child : children) {
    const auto child_id = static_cast<std::uint32_t>(words_->nodes.size());
    for (const std::uint32_t w : child->words)
      leaf_of_[w] = child_id;
    parent.children.push_back(child_id);
    words_->nodes.push_back(child);
    owned_.push_back(std::move(child));
  }
}

FeatureSet IncrementalVocabulary::extract(const FeatureSet& features) {
  return quantise(*words_, options_.max_checks, features);
}

FeatureSet IncrementalVocabulary::learn(const FeatureSet& features) {
  checkInput(*words_, features);
  fixKind(features);
  published_.reset();
  FeatureSet out = features;
  out.words.resize(features.size());
  std::vector<std::uint32_t> seen(features.size());
  std::vector<Queued> queue;
  for (int i = 0; i < features.descriptors.rows; ++i) {
    const std::uint8_t* descriptor = features.descriptors.ptr<std::uint8_t>(i);
    std::uint32_t w = nearest(*words_, options_.max_checks, descriptor, queue);
    if (w == kNone) {
      w = static_cast<std::uint32_t>(words_->document_frequency.size());
      insert(w, descriptor);
    }
    out.words[i] = WordId(w);
    seen[i] = w;
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (const std::uint32_t w : seen)
    ++words_->document_frequency[w];
  ++words_->documents;
  return out;
}

namespace {

// The distinct valid words of a feature set learnt earlier, checked against the ids made so far.
std::vector<std::uint32_t> distinctWords(const FeatureSet& with_words, std::size_t ids, const char* what) {
  std::vector<std::uint32_t> words;
  for (const WordId w : with_words.words) {
    if (!w.valid()) continue;
    if (w.value >= ids)
      throw std::invalid_argument(std::string("incremental_vocabulary: ") + what + ": word " +
                                  std::to_string(w.value) + " was never made (" + std::to_string(ids) +
                                  " ids)");
    words.push_back(static_cast<std::uint32_t>(w.value));
  }
  std::sort(words.begin(), words.end());
  words.erase(std::unique(words.begin(), words.end()), words.end());
  return words;
}

}  // namespace

void IncrementalVocabulary::forget(const FeatureSet& with_words) {
  const std::vector<std::uint32_t> words =
      distinctWords(with_words, words_->document_frequency.size(), "forget");
  for (const std::uint32_t w : words)
    if (words_->document_frequency[w] == 0)
      throw std::invalid_argument("incremental_vocabulary: forget: word " + std::to_string(w) +
                                  " is in no learnt feature set (forgotten twice?)");
  if (words_->documents == 0) throw std::invalid_argument("incremental_vocabulary: forget: nothing learnt");
  published_.reset();
  for (const std::uint32_t w : words)
    if (--words_->document_frequency[w] == 0) remove(w);
  --words_->documents;
}

void IncrementalVocabulary::relearn(const FeatureSet& with_words) {
  checkInput(*words_, with_words);
  fixKind(with_words);
  published_.reset();
  // A word removed since comes back with the descriptor of this set's first feature quantised to it: not
  // the descriptor that made the word, but one within new_word_distance of it, so long-term memory needs
  // no dictionary of its own (its locations' features carry descriptors and words).
  for (int i = 0; i < with_words.descriptors.rows; ++i) {
    const WordId w = with_words.words.at(std::size_t(i));
    if (!w.valid()) continue;
    const auto id = static_cast<std::uint32_t>(w.value);
    if (id >= words_->document_frequency.size() || words_->document_frequency[id] == 0) {
      if (id < leaf_of_.size() && leaf_of_[id] != kNone) continue;  // already back, from an earlier feature
      insert(id, with_words.descriptors.ptr<std::uint8_t>(i));
    }
  }
  for (const std::uint32_t w : distinctWords(with_words, words_->document_frequency.size(), "relearn"))
    ++words_->document_frequency[w];
  ++words_->documents;
}

BowVector IncrementalVocabulary::bagOfWords(const FeatureSet& with_words) const {
  return bag(*words_, with_words);
}

std::shared_ptr<const VocabularyVersion> IncrementalVocabulary::version() {
  if (!published_) {
    published_ = std::make_shared<const IncrementalVersion>(*words_, options_.max_checks);
    // The version shares every node now: the next change to one copies it first.
    std::fill(owned_.begin(), owned_.end(), nullptr);
  }
  return published_;
}

void IncrementalVocabulary::restore(const std::vector<std::uint8_t>& contents) {
  if (words_->documents > 0 || words_->live_words > 0)
    throw std::logic_error("incremental_vocabulary: restore() into a vocabulary that has learnt already");
  BlobReader blob(contents.data(), contents.size(), "incremental_vocabulary contents");
  if (const std::string format = blob.getString(); format != kContentsFormat)
    throw std::runtime_error("incremental_vocabulary: the saved vocabulary is '" + format +
                             "', not an incremental vocabulary of this build ('" + kContentsFormat + "')");
  auto words = std::make_unique<Words>();
  if (blob.get<std::uint8_t>()) {
    DescriptorKind kind;
    kind.name = blob.getString();
    kind.bits = blob.get<std::int32_t>();
    kind.metric = static_cast<DescriptorMetric>(blob.get<std::int32_t>());
    words->kind = kind;
    words->bytes = kind.bytes();
  }
  words->new_word_bits = blob.get<std::int32_t>();
  words->documents = blob.get<std::uint64_t>();
  words->document_frequency = blob.getVector<std::uint32_t>();
  const auto node_count = blob.get<std::uint64_t>();
  if (node_count == 0 || node_count > contents.size())
    throw std::runtime_error("incremental_vocabulary: the saved vocabulary has " +
                             std::to_string(node_count) + " index nodes");
  words->nodes.clear();
  std::vector<std::uint32_t> leaf_of(words->document_frequency.size(), kNone);
  for (std::uint64_t n = 0; n < node_count; ++n) {
    auto node = std::make_shared<Node>();
    node->centroid = blob.getVector<std::uint8_t>();
    node->children = blob.getVector<std::uint32_t>();
    node->words = blob.getVector<std::uint32_t>();
    node->descriptors = blob.getVector<std::uint8_t>();
    const bool consistent = node->descriptors.size() == node->words.size() * std::size_t(words->bytes) &&
                            (node->centroid.empty() || node->centroid.size() == std::size_t(words->bytes)) &&
                            std::all_of(node->children.begin(), node->children.end(),
                                        [&](std::uint32_t c) { return c < node_count; });
    if (!consistent)
      throw std::runtime_error("incremental_vocabulary: saved index node " + std::to_string(n) +
                               " is corrupt");
    for (const std::uint32_t w : node->words) {
      if (w >= leaf_of.size() || words->document_frequency[w] == 0)
        throw std::runtime_error("incremental_vocabulary: saved index node " + std::to_string(n) +
                                 " holds word " + std::to_string(w) + ", which has no document");
      leaf_of[w] = static_cast<std::uint32_t>(n);
      ++words->live_words;
    }
    words->nodes.push_back(std::move(node));
  }
  blob.expectEnd();
  if (words->kind && words->new_word_bits != distanceInBits(options_.new_word_distance, *words->kind))
    throw std::runtime_error(
        "incremental_vocabulary: the saved vocabulary made words at " + std::to_string(words->new_word_bits) +
        " bits, this composition's new_word_distance " + std::to_string(options_.new_word_distance) +
        " gives " + std::to_string(distanceInBits(options_.new_word_distance, *words->kind)));
  words_ = std::move(words);
  leaf_of_ = std::move(leaf_of);
  owned_.assign(words_->nodes.size(), nullptr);  // shared with nothing yet, but copying on write is harmless
  published_.reset();
}

double IncrementalVocabulary::idf(WordId word) const {
  if (!word.valid() || word.value >= words_->document_frequency.size() ||
      words_->document_frequency[word.value] == 0)
    throw std::invalid_argument("incremental_vocabulary: word " + std::to_string(word.value) + " is unknown");
  return std::log(double(words_->documents) / words_->document_frequency[word.value]);
}

std::size_t IncrementalVocabulary::wordCount() const {
  return words_->live_words;
}

std::size_t IncrementalVocabulary::documentCount() const {
  return words_->documents;
}

std::string IncrementalVocabulary::description() const {
  const std::string distance =
      words_->kind ? std::to_string(words_->new_word_bits) + " of " + describe(*words_->kind)
                   : std::to_string(options_.new_word_distance) + " of the bits (no kind learnt yet)";
  return "incremental_vocabulary: " + std::to_string(words_->live_words) + " words (of " +
         std::to_string(words_->document_frequency.size()) + " made) from " +
         std::to_string(words_->documents) + " feature sets, new_word_distance " + distance + ", tree of " +
         std::to_string(words_->nodes.size()) + " nodes (branching " + std::to_string(options_.branching) +
         ", leaf_size " + std::to_string(options_.leaf_size) + "), " + std::to_string(options_.max_checks) +
         " checks per query";
}

void IncrementalVocabulary::registerWith(ComponentRegistry& registry) {
  registry.add<VisualVocabulary, IncrementalVocabulary>(
      "incremental_vocabulary",
      "F (visual words): vocabulary grown from the keyframes (RTAB-Map-like, no file, any binary "
      "descriptor), "
      "tf-idf, L1 score");
}

}  // namespace modslam
