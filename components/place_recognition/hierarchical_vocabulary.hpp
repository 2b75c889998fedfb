// HierarchicalVocabulary — role F (visual words): a trained DBoW2 vocabulary, a hierarchical k-means tree of
// binary descriptors (ORB's 256 bits, or any other length) whose leaves are the words. Registered as
// "dbow2_vocabulary" (for the VisualVocabulary interface).
//
//   inputs:     FeatureSet with binary descriptors of the file's length (extract, learn); a FeatureSet with
//               words (bagOfWords). descriptorRefusal() refuses a kind of another length at start-up: a
//               vocabulary trained on one descriptor quantises no other.
//   output:     the FeatureSet with `words` filled (the leaf reached by descending from the root, at each
//               level to the child with the smallest Hamming distance, the first one on ties, as DBoW2
//               does); the tf-idf bag of words: per word count x idf (the word's stored weight),
//               L1-normalised, sorted by word, words of weight 0 left out (DBoW2 does the same; the tf's 1/n
//               cancels in the normalisation).
//   parameters: file (required): the vocabulary, in either format users already have:
//               - ORB-SLAM2's text ORBvoc.txt: a line `k L scoringType weightingType`, then one line per node
//                 from node 1 on: `parentId isLeaf d0 ... d(B-1) weight` (the B descriptor bytes in decimal;
//                 B = 32 for ORB, and the same on every line); the leaves are the words, numbered in order
//                 of appearance;
//               - DBoW2's OpenCV FileStorage YAML, optionally gzipped (.yml.gz):
//                 vocabulary {k, L, scoringType, weightingType, nodes [{nodeId, parentId, weight,
//                 descriptor (B bytes in decimal)}], words [{wordId, nodeId}]}.
//               The format is told by content: gzip magic or a `%YAML` first line mean FileStorage, anything
//               else is read as text.
//
// Only scoringType 0 (L1_NORM) and weightingType 0 (TF_IDF) are accepted: they are what ORB-SLAM2 and every
// ORB vocabulary in use were built with, bowScore() is the L1 score, and reweighting a file built for
// another scheme would silently change what its weights mean. Anything the tree needs to be well formed is
// checked on loading and a broken file is refused with a std::runtime_error naming the file and the problem
// (with the line for the text format): truncation, unparsable or out-of-range fields, a descriptor whose
// length differs from the first node's, a parent id that is not an earlier node or is a leaf, an inner node
// without children or with more than k, a tree deeper than L, no words. Node ids must grow from parent to
// child and, in YAML, the word ids must follow node order, as DBoW2 writes them; that makes save() reproduce
// the word ids of the file.
//
// Immutable after construction: extract(), learn() and every const method may run from any number of
// threads at once, and version() shares the vocabulary's tree instead of copying it.
// A word costs one descent: L levels of k centroid distances per feature, whatever the number of words.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "components/place_recognition/visual_vocabulary.hpp"

namespace modslam {

class ComponentRegistry;
class Parameters;

// One node of the tree as files store it; node 0 is the root (its descriptor and weight are unused).
struct VocabularyNode {
  std::uint32_t parent = 0;
  bool leaf = false;
  std::vector<std::uint8_t> descriptor;  // the same length in every node but the root (empty)
  double weight = 0;                     // the idf for a word, 0 for inner nodes
};

class HierarchicalVocabulary : public VisualVocabulary {
 public:
  // Loads `file` (either format, see above); throws std::runtime_error naming the file and the problem.
  explicit HierarchicalVocabulary(const std::filesystem::path& file);
  // Reads `file`; a file that cannot be loaded is a ConfigError naming the key and the problem.
  explicit HierarchicalVocabulary(Parameters& parameters);
  // A tree built in memory (the trainer): nodes[0] the root, every parent id smaller than its child's, the
  // leaves the words in node order. `source` names it in messages and description(). Throws
  // std::runtime_error for a malformed tree, as loading does.
  HierarchicalVocabulary(int k, int levels, std::vector<VocabularyNode> nodes, std::string source);

  // A binary kind whose rows are descriptorBytes() long; otherwise why not, naming the file.
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  // Reads only immutable state: safe from any number of threads. Throws std::invalid_argument for
  // descriptors that are not binary rows of descriptorBytes().
  FeatureSet extract(const FeatureSet& features) override;
  // Only quantises: a trained vocabulary does not change.
  FeatureSet learn(const FeatureSet& features) override { return extract(features); }
  // Trained words and weights do not depend on the keyframes shown: nothing to forget or relearn.
  void forget(const FeatureSet&) override {}
  void relearn(const FeatureSet&) override {}
  // Throws std::invalid_argument for a word id outside the vocabulary.
  BowVector bagOfWords(const FeatureSet& with_words) const override;
  std::shared_ptr<const VocabularyVersion> version() override;
  // Checks that the contents name a tree with this one's words (its checksum); nothing to load.
  void restore(const std::vector<std::uint8_t>& contents) override;
  std::size_t wordCount() const override;
  std::string description() const override;

  // The word of one descriptor of descriptorBytes() bytes.
  WordId quantise(const std::uint8_t* descriptor) const;
  double wordWeight(WordId word) const;
  int branching() const;
  int levels() const;
  int descriptorBytes() const;  // of every node's descriptor: the length the vocabulary quantises
  std::size_t nodeCount() const { return nodes().size(); }
  const std::vector<VocabularyNode>& nodes() const;

  // Writes ORB-SLAM2's text format (nodes in id order, so the words keep their ids); throws
  // std::runtime_error naming the file when it cannot be written.
  void save(const std::filesystem::path& file) const;

  static void registerWith(ComponentRegistry& registry);

  // What the file readers (in the .cpp) produce and the constructors check, and the checked tree with its
  // search layout, shared with the versions handed out; opaque here.
  struct LoadedTree;
  struct Tree;

 private:
  explicit HierarchicalVocabulary(LoadedTree&& tree);

  std::shared_ptr<const Tree> tree_;
  std::shared_ptr<const VocabularyVersion> version_;
};

}  // namespace modslam
