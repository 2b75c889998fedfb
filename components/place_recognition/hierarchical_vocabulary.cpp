#include "components/place_recognition/hierarchical_vocabulary.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

#include <opencv2/core.hpp>

#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"
#include "core/entities/descriptor.hpp"
#include "core/serialisation/blob.hpp"

namespace modslam {

// What a loader hands to the common constructor, which checks the tree: `where(node)` says where a node
// came from in messages ("line 12 (node 11)" for text, "node 11" for YAML).
struct HierarchicalVocabulary::LoadedTree {
  int k = 0;
  int levels = 0;
  std::vector<VocabularyNode> nodes;
  std::string source;
  std::function<std::string(std::uint32_t)> where;
};

struct HierarchicalVocabulary::Tree {
  std::string source;
  int k = 0;
  int levels = 0;
  int bytes = 0;  // of every descriptor
  std::vector<VocabularyNode> nodes;
  // Search layout: node n's children are child_index[child_begin[n] .. child_begin[n + 1]), their
  // descriptors child_bytes[bytes x (...)] in the same order, so a descent reads each level's candidates
  // contiguously.
  std::vector<std::uint32_t> child_begin;
  std::vector<std::uint32_t> child_index;
  std::vector<std::uint8_t> child_bytes;
  std::vector<std::uint32_t> node_word;  // word of a leaf node
  std::vector<std::uint32_t> word_nodes;
  std::vector<double> word_weight;
  std::uint64_t checksum = 0;  // of the nodes (treeChecksum): what a map file records of this vocabulary
};

namespace {

constexpr std::uint32_t kNoWord = std::numeric_limits<std::uint32_t>::max();

constexpr const char* kContentsFormat = "modslam dbow2_vocabulary 1";

// FNV-1a over every node's parent, leaf flag, descriptor and weight: the same for a tree whatever file format
// it was read from, different for any other tree.
std::uint64_t treeChecksum(const std::vector<VocabularyNode>& nodes) {
  std::uint64_t hash = 1469598103934665603ull;
  const auto add = [&hash](const void* data, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
      hash ^= static_cast<const std::uint8_t*>(data)[i];
      hash *= 1099511628211ull;
    }
  };
  for (const VocabularyNode& node : nodes) {
    add(&node.parent, sizeof(node.parent));
    add(&node.leaf, sizeof(node.leaf));
    add(node.descriptor.data(), node.descriptor.size());
    add(&node.weight, sizeof(node.weight));
  }
  return hash;
}

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error("vocabulary " + source + ": " + what);
}

void checkSchemes(const std::string& source, int scoring, int weighting) {
  if (scoring != 0)
    fail(source, "scoringType " + std::to_string(scoring) +
                     " is not supported (only 0, L1_NORM: the score bowScore() computes)");
  if (weighting != 0)
    fail(source, "weightingType " + std::to_string(weighting) + " is not supported (only 0, TF_IDF)");
}

std::string readWhole(const std::filesystem::path& file) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) fail(file.string(), "is not a readable file");
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file.string(), "cannot be opened");
  std::string content;
  in.seekg(0, std::ios::end);
  content.resize(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  in.read(content.data(), static_cast<std::streamsize>(content.size()));
  if (!in) fail(file.string(), "cannot be read");
  return content;
}

bool isSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

// Splits a line into whitespace-separated fields.
void splitFields(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isSpace(line[i]))
      ++i;
    const std::size_t start = i;
    while (i < line.size() && !isSpace(line[i]))
      ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
}

template <class T>
bool parseNumber(std::string_view field, T& value) {
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  return error == std::errc() && end == field.data() + field.size();
}

// ORB-SLAM2's ORBvoc.txt.
HierarchicalVocabulary::LoadedTree loadText(const std::filesystem::path& file, const std::string& content) {
  HierarchicalVocabulary::LoadedTree tree;
  tree.source = file.string();
  const std::string& source = tree.source;
  std::vector<std::string_view> fields;
  std::vector<std::size_t> node_line{0};  // line of each node (the root has none)
  std::size_t line_number = 0;
  std::size_t position = 0;
  bool header_read = false;
  std::size_t descriptor_bytes = 0;
  while (position < content.size()) {
    std::size_t end = content.find('\n', position);
    if (end == std::string::npos) end = content.size();
    const std::string_view line(content.data() + position, end - position);
    position = end + 1;
    ++line_number;
    splitFields(line, fields);
    const std::string at = "line " + std::to_string(line_number);
    if (!header_read) {
      int scoring = 0, weighting = 0;
      if (fields.size() != 4 || !parseNumber(fields[0], tree.k) || !parseNumber(fields[1], tree.levels) ||
          !parseNumber(fields[2], scoring) || !parseNumber(fields[3], weighting))
        fail(source, at + ": expected the header 'k L scoringType weightingType' (4 integers)");
      checkSchemes(source, scoring, weighting);
      header_read = true;
      tree.nodes.emplace_back();  // the root
      continue;
    }
    if (fields.empty()) continue;
    // The first node's line tells the descriptor length; every other line must agree.
    if (descriptor_bytes == 0) {
      if (fields.size() < 4)
        fail(source, at + ": expected parent id, leaf flag, descriptor bytes and weight, found " +
                         std::to_string(fields.size()) + " fields");
      descriptor_bytes = fields.size() - 3;
    }
    const std::size_t expected = 3 + descriptor_bytes;
    if (fields.size() != expected)
      fail(source,
           at + ": expected " + std::to_string(expected) + " fields (parent id, leaf flag, " +
               std::to_string(descriptor_bytes) + " descriptor bytes as on the first node, weight), found " +
               std::to_string(fields.size()) + " (truncated line or a descriptor of another length?)");
    VocabularyNode node;
    int leaf = 0;
    if (!parseNumber(fields[0], node.parent))
      fail(source, at + ": parent id '" + std::string(fields[0]) + "'");
    if (!parseNumber(fields[1], leaf) || (leaf != 0 && leaf != 1))
      fail(source, at + ": leaf flag '" + std::string(fields[1]) + "' is not 0 or 1");
    node.leaf = leaf == 1;
    node.descriptor.resize(descriptor_bytes);
    for (std::size_t b = 0; b < descriptor_bytes; ++b) {
      unsigned value = 0;
      if (!parseNumber(fields[2 + b], value) || value > 255)
        fail(source, at + ": descriptor byte " + std::to_string(b) + " '" + std::string(fields[2 + b]) +
                         "' is not an integer in [0, 255]");
      node.descriptor[b] = static_cast<std::uint8_t>(value);
    }
    if (!parseNumber(fields[expected - 1], node.weight))
      fail(source, at + ": weight '" + std::string(fields[expected - 1]) + "' is not a number");
    tree.nodes.push_back(node);
    node_line.push_back(line_number);
  }
  if (!header_read) fail(source, "is empty");
  tree.where = [node_line](std::uint32_t node) {
    return "line " + std::to_string(node_line[node]) + " (node " + std::to_string(node) + ")";
  };
  return tree;
}

int readInt(const cv::FileNode& parent, const char* key, const std::string& source, const std::string& at) {
  const cv::FileNode n = parent[key];
  if (!n.isInt()) fail(source, at + key + " is missing or not an integer");
  return static_cast<int>(n);
}

// DBoW2's cv::FileStorage layout, plain or gzipped.
HierarchicalVocabulary::LoadedTree loadFileStorage(const std::filesystem::path& file) {
  HierarchicalVocabulary::LoadedTree tree;
  tree.source = file.string();
  const std::string& source = tree.source;
  cv::FileStorage storage;
  try {
    if (!storage.open(file.string(), cv::FileStorage::READ)) fail(source, "cannot be opened as FileStorage");
    const cv::FileNode vocabulary = storage["vocabulary"];
    if (!vocabulary.isMap()) fail(source, "has no 'vocabulary' map");
    tree.k = readInt(vocabulary, "k", source, "vocabulary.");
    tree.levels = readInt(vocabulary, "L", source, "vocabulary.");
    checkSchemes(source, readInt(vocabulary, "scoringType", source, "vocabulary."),
                 readInt(vocabulary, "weightingType", source, "vocabulary."));
    const cv::FileNode nodes = vocabulary["nodes"];
    if (!nodes.isSeq()) fail(source, "vocabulary.nodes is missing or not a sequence");
    const std::size_t count = nodes.size();
    tree.nodes.resize(count + 1);
    std::vector<bool> seen(count + 1, false);
    std::vector<bool> has_children(count + 1, false);
    std::size_t descriptor_bytes = 0;
    for (std::size_t i = 0; i < count; ++i) {
      const cv::FileNode n = nodes[static_cast<int>(i)];
      const std::string at = "vocabulary.nodes[" + std::to_string(i) + "].";
      const int id = readInt(n, "nodeId", source, at);
      const int parent = readInt(n, "parentId", source, at);
      if (id < 1 || std::size_t(id) > count || seen[id])
        fail(source, at + "nodeId " + std::to_string(id) + " is a duplicate or outside [1, " +
                         std::to_string(count) + "]");
      if (parent < 0 || std::size_t(parent) > count)
        fail(source,
             at + "parentId " + std::to_string(parent) + " is outside [0, " + std::to_string(count) + "]");
      seen[id] = true;
      has_children[parent] = true;
      VocabularyNode& node = tree.nodes[id];
      node.parent = static_cast<std::uint32_t>(parent);
      const cv::FileNode weight = n["weight"];
      if (!weight.isReal() && !weight.isInt()) fail(source, at + "weight is missing or not a number");
      node.weight = static_cast<double>(weight);
      const cv::FileNode descriptor = n["descriptor"];
      if (!descriptor.isString()) fail(source, at + "descriptor is missing or not a string");
      std::vector<std::string_view> fields;
      const std::string text = static_cast<std::string>(descriptor);
      splitFields(text, fields);
      if (descriptor_bytes == 0) descriptor_bytes = fields.size();  // the first node tells the length
      if (fields.empty() || fields.size() != descriptor_bytes)
        fail(source,
             at + "descriptor has " + std::to_string(fields.size()) + " bytes, expected " +
                 (descriptor_bytes == 0 ? std::string("at least 1")
                                        : std::to_string(descriptor_bytes) + " as on the first node"));
      node.descriptor.resize(descriptor_bytes);
      for (std::size_t b = 0; b < descriptor_bytes; ++b) {
        unsigned value = 0;
        if (!parseNumber(fields[b], value) || value > 255)
          fail(source, at + "descriptor byte " + std::to_string(b) + " '" + std::string(fields[b]) +
                           "' is not an integer in [0, 255]");
        node.descriptor[b] = static_cast<std::uint8_t>(value);
      }
    }
    for (std::size_t id = 1; id <= count; ++id)
      tree.nodes[id].leaf = !has_children[id];

    // DBoW2 numbers the words in node order; require it so that the ids survive a save() in text format.
    const cv::FileNode words = vocabulary["words"];
    if (!words.isSeq()) fail(source, "vocabulary.words is missing or not a sequence");
    std::vector<std::uint32_t> leaves;
    for (std::size_t id = 1; id <= count; ++id)
      if (tree.nodes[id].leaf) leaves.push_back(static_cast<std::uint32_t>(id));
    if (words.size() != leaves.size())
      fail(source, "vocabulary.words lists " + std::to_string(words.size()) + " words but the tree has " +
                       std::to_string(leaves.size()) + " leaves");
    for (std::size_t i = 0; i < words.size(); ++i) {
      const std::string at = "vocabulary.words[" + std::to_string(i) + "].";
      const int word = readInt(words[static_cast<int>(i)], "wordId", source, at);
      const int node = readInt(words[static_cast<int>(i)], "nodeId", source, at);
      if (word < 0 || std::size_t(word) >= leaves.size() || leaves[word] != std::uint32_t(node))
        fail(source, at + "word " + std::to_string(word) + " -> node " + std::to_string(node) +
                         " does not number the leaves in node order (as DBoW2 does)");
    }
  } catch (const cv::Exception& e) {
    fail(source, std::string("is not a readable FileStorage file: ") + e.what());
  }
  tree.where = [](std::uint32_t node) { return "node " + std::to_string(node); };
  return tree;
}

HierarchicalVocabulary::LoadedTree loadAny(const std::filesystem::path& file) {
  std::string content = readWhole(file);
  const bool gzip =
      content.size() >= 2 && std::uint8_t(content[0]) == 0x1f && std::uint8_t(content[1]) == 0x8b;
  if (gzip || content.starts_with("%YAML")) return loadFileStorage(file);
  return loadText(file, content);
}

}  // namespace

HierarchicalVocabulary::HierarchicalVocabulary(const std::filesystem::path& file)
    : HierarchicalVocabulary(loadAny(file)) {}

// A function-try-block: what the delegated constructor throws about the file becomes a ConfigError naming
// the key.
HierarchicalVocabulary::HierarchicalVocabulary(Parameters& parameters) try
    : HierarchicalVocabulary(std::filesystem::path(parameters.require<std::string>("file"))) {
} catch (const ConfigError&) {
  throw;
} catch (const std::runtime_error& e) {
  throw ConfigError(parameters.keyPath("file") + ": " + e.what());
}

HierarchicalVocabulary::HierarchicalVocabulary(int k, int levels, std::vector<VocabularyNode> nodes,
                                               std::string source)
    : HierarchicalVocabulary(LoadedTree{k, levels, std::move(nodes), std::move(source),
                                        [](std::uint32_t node) { return "node " + std::to_string(node); }}) {}

HierarchicalVocabulary::HierarchicalVocabulary(LoadedTree&& loaded) {
  Tree tree;
  tree.source = std::move(loaded.source);
  tree.k = loaded.k;
  tree.levels = loaded.levels;
  tree.nodes = std::move(loaded.nodes);
  const std::string& source = tree.source;
  std::vector<VocabularyNode>& nodes = tree.nodes;
  if (tree.k < 2) fail(source, "k = " + std::to_string(tree.k) + ", must be at least 2");
  if (tree.levels < 1) fail(source, "L = " + std::to_string(tree.levels) + ", must be at least 1");
  if (nodes.size() < 2 || nodes[0].leaf) fail(source, "the tree has no words (no nodes below the root)");
  tree.bytes = static_cast<int>(nodes[1].descriptor.size());
  if (tree.bytes == 0) fail(source, loaded.where(1) + ": the descriptor is empty");
  const std::size_t count = nodes.size();
  std::vector<std::uint32_t> children(count, 0);
  std::vector<int> depth(count, 0);
  for (std::size_t i = 1; i < count; ++i) {
    const VocabularyNode& node = nodes[i];
    const auto id = static_cast<std::uint32_t>(i);
    if (node.parent >= id)
      fail(source, loaded.where(id) + ": parent id " + std::to_string(node.parent) +
                       " is not an earlier node (ids must grow from parent to child)");
    if (nodes[node.parent].leaf)
      fail(source, loaded.where(id) + ": parent " + std::to_string(node.parent) + " is a leaf");
    if (++children[node.parent] > std::uint32_t(tree.k))
      fail(source, loaded.where(id) + ": node " + std::to_string(node.parent) +
                       " has more than k = " + std::to_string(tree.k) + " children");
    depth[i] = depth[node.parent] + 1;
    if (depth[i] > tree.levels)
      fail(source, loaded.where(id) + ": depth " + std::to_string(depth[i]) +
                       " exceeds L = " + std::to_string(tree.levels));
    if (!std::isfinite(node.weight) || node.weight < 0)
      fail(source, loaded.where(id) + ": weight " + std::to_string(node.weight) + " is not finite and >= 0");
    if (node.descriptor.size() != std::size_t(tree.bytes))
      fail(source, loaded.where(id) + ": descriptor of " + std::to_string(node.descriptor.size()) +
                       " bytes, node 1's has " + std::to_string(tree.bytes));
  }
  for (std::size_t i = 0; i < count; ++i)
    if (!nodes[i].leaf && children[i] == 0)
      fail(source, (i == 0 ? std::string("the root") : loaded.where(static_cast<std::uint32_t>(i))) +
                       " is an inner node without children (truncated file?)");

  const std::size_t bytes = std::size_t(tree.bytes);
  tree.child_begin.assign(count + 1, 0);
  for (std::size_t i = 0; i < count; ++i)
    tree.child_begin[i + 1] = tree.child_begin[i] + children[i];
  tree.child_index.resize(count - 1);
  tree.child_bytes.resize((count - 1) * bytes);
  std::vector<std::uint32_t> fill(tree.child_begin.begin(), tree.child_begin.end() - 1);
  tree.node_word.assign(count, kNoWord);
  for (std::size_t i = 1; i < count; ++i) {
    const std::uint32_t slot = fill[nodes[i].parent]++;
    tree.child_index[slot] = static_cast<std::uint32_t>(i);
    std::memcpy(tree.child_bytes.data() + slot * bytes, nodes[i].descriptor.data(), bytes);
    if (nodes[i].leaf) {
      tree.node_word[i] = static_cast<std::uint32_t>(tree.word_nodes.size());
      tree.word_nodes.push_back(static_cast<std::uint32_t>(i));
      tree.word_weight.push_back(nodes[i].weight);
    }
  }
  tree.checksum = treeChecksum(tree.nodes);
  tree_ = std::make_shared<const Tree>(std::move(tree));
}

namespace {

using Tree = HierarchicalVocabulary::Tree;

WordId quantiseOne(const Tree& tree, const std::uint8_t* descriptor) {
  const int bytes = tree.bytes;
  std::uint32_t node = 0;
  while (tree.child_begin[node] != tree.child_begin[node + 1]) {
    const std::uint32_t begin = tree.child_begin[node];
    const std::uint32_t end = tree.child_begin[node + 1];
    std::uint32_t best = begin;
    int best_distance = std::numeric_limits<int>::max();
    for (std::uint32_t c = begin; c < end; ++c) {
      const int distance =
          hammingDistance(tree.child_bytes.data() + std::size_t(c) * bytes, descriptor, bytes);
      if (distance < best_distance) {
        best_distance = distance;
        best = c;
      }
    }
    node = tree.child_index[best];
  }
  return WordId(tree.node_word[node]);
}

std::string refusal(const Tree& tree, const DescriptorKind& kind) {
  if (std::string binary = binaryDescriptorRefusal("dbow2_vocabulary", kind); !binary.empty()) return binary;
  if (kind.bytes() != tree.bytes)
    return "dbow2_vocabulary: " + tree.source + " holds " + std::to_string(tree.bytes) +
           "-byte descriptors and cannot quantise " + describe(kind) + " (" + std::to_string(kind.bytes()) +
           " bytes); train one for it with modslam_vocab";
  return {};
}

FeatureSet quantiseAll(const Tree& tree, const FeatureSet& features) {
  if (const std::string why = refusal(tree, features.descriptor_kind); !why.empty())
    throw std::invalid_argument(why);
  const cv::Mat& d = features.descriptors;
  if (d.rows != static_cast<int>(features.size()) ||
      (d.rows > 0 && (d.type() != CV_8UC1 || d.cols != tree.bytes)))
    throw std::invalid_argument("dbow2_vocabulary: expected one " + std::to_string(tree.bytes) +
                                "-byte CV_8UC1 descriptor row per keypoint");
  FeatureSet out = features;
  out.words.resize(features.size());
  for (int i = 0; i < d.rows; ++i)
    out.words[i] = quantiseOne(tree, d.ptr<std::uint8_t>(i));
  return out;
}

BowVector bag(const Tree& tree, const FeatureSet& with_words) {
  std::vector<std::uint32_t> words;
  words.reserve(with_words.words.size());
  for (const WordId w : with_words.words) {
    if (!w.valid()) continue;
    if (w.value >= tree.word_weight.size())
      throw std::invalid_argument("dbow2_vocabulary: word " + std::to_string(w.value) + " is not in " +
                                  tree.source);
    words.push_back(static_cast<std::uint32_t>(w.value));
  }
  return tfIdfBag(std::move(words), [&](std::uint32_t w) { return double(tree.word_weight[w]); });
}

// A trained vocabulary is not stored in a map: its source and checksum are, and restore() checks them.
std::vector<std::uint8_t> referenceContents(const Tree& tree) {
  BlobWriter blob;
  blob.putString(kContentsFormat);
  blob.putString(tree.source);
  blob.put(tree.checksum);
  return std::move(blob.bytes());
}

// The vocabulary never changes, so a version is its tree.
class TreeVersion : public VocabularyVersion {
 public:
  explicit TreeVersion(std::shared_ptr<const Tree> tree) : tree_(std::move(tree)) {}
  FeatureSet quantise(const FeatureSet& features) const override { return quantiseAll(*tree_, features); }
  BowVector bagOfWords(const FeatureSet& with_words) const override { return bag(*tree_, with_words); }
  std::size_t wordCount() const override { return tree_->word_nodes.size(); }
  std::vector<std::uint8_t> contents() const override { return referenceContents(*tree_); }

 private:
  std::shared_ptr<const Tree> tree_;
};

}  // namespace

std::string HierarchicalVocabulary::descriptorRefusal(const DescriptorKind& kind) const {
  return refusal(*tree_, kind);
}

WordId HierarchicalVocabulary::quantise(const std::uint8_t* descriptor) const {
  return quantiseOne(*tree_, descriptor);
}

FeatureSet HierarchicalVocabulary::extract(const FeatureSet& features) {
  return quantiseAll(*tree_, features);
}

double HierarchicalVocabulary::wordWeight(WordId word) const {
  if (!word.valid() || word.value >= tree_->word_weight.size())
    throw std::invalid_argument("dbow2_vocabulary: word " + std::to_string(word.value) + " is not in " +
                                tree_->source);
  return tree_->word_weight[word.value];
}

BowVector HierarchicalVocabulary::bagOfWords(const FeatureSet& with_words) const {
  return bag(*tree_, with_words);
}

std::shared_ptr<const VocabularyVersion> HierarchicalVocabulary::version() {
  if (!version_) version_ = std::make_shared<const TreeVersion>(tree_);
  return version_;
}

void HierarchicalVocabulary::restore(const std::vector<std::uint8_t>& contents) {
  BlobReader blob(contents.data(), contents.size(), "dbow2_vocabulary contents");
  if (const std::string format = blob.getString(); format != kContentsFormat)
    throw std::runtime_error("dbow2_vocabulary: the map's vocabulary is '" + format +
                             "', this composition's is the trained vocabulary " + tree_->source);
  const std::string source = blob.getString();
  const auto checksum = blob.get<std::uint64_t>();
  blob.expectEnd();
  if (checksum != tree_->checksum)
    throw std::runtime_error("dbow2_vocabulary: the map was made with " + source + " (checksum " +
                             std::to_string(checksum) + "), this composition's " + tree_->source +
                             " has other words (checksum " + std::to_string(tree_->checksum) + ")");
}

std::size_t HierarchicalVocabulary::wordCount() const {
  return tree_->word_nodes.size();
}
int HierarchicalVocabulary::branching() const {
  return tree_->k;
}
int HierarchicalVocabulary::levels() const {
  return tree_->levels;
}
int HierarchicalVocabulary::descriptorBytes() const {
  return tree_->bytes;
}
const std::vector<VocabularyNode>& HierarchicalVocabulary::nodes() const {
  return tree_->nodes;
}

std::string HierarchicalVocabulary::description() const {
  return "dbow2_vocabulary: k=" + std::to_string(tree_->k) + " L=" + std::to_string(tree_->levels) + ", " +
         std::to_string(wordCount()) + " words of " + std::to_string(tree_->bytes) +
         "-byte descriptors, from " + tree_->source;
}

void HierarchicalVocabulary::save(const std::filesystem::path& file) const {
  const std::vector<VocabularyNode>& nodes = tree_->nodes;
  std::string out = std::to_string(tree_->k) + " " + std::to_string(tree_->levels) + " 0 0\n";
  out.reserve(nodes.size() * (4 * std::size_t(tree_->bytes) + 24));
  char buffer[64];
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    const VocabularyNode& node = nodes[i];
    out += std::to_string(node.parent);
    out += node.leaf ? " 1" : " 0";
    for (const std::uint8_t byte : node.descriptor) {
      out += ' ';
      out += std::to_string(byte);
    }
    out += ' ';
    // Shortest representation that reads back to the same double.
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), node.weight);
    out.append(buffer, result.ptr);
    out += '\n';
  }
  std::ofstream stream(file, std::ios::binary | std::ios::trunc);
  stream.write(out.data(), static_cast<std::streamsize>(out.size()));
  stream.close();
  if (!stream) fail(file.string(), "cannot be written");
}

void HierarchicalVocabulary::registerWith(ComponentRegistry& registry) {
  registry.add<VisualVocabulary, HierarchicalVocabulary>(
      "dbow2_vocabulary",
      "F (visual words): trained DBoW2 / ORB-SLAM2 vocabulary (ORBvoc.txt or FileStorage .yml[.gz]) of any "
      "binary descriptor length, tf-idf, L1 score");
}

}  // namespace modslam
