// IncrementalVocabulary — role F (visual words): a flat vocabulary of binary words that grows from the
// keyframes it learns, as RTAB-Map's does; it needs no trained file, so it is the composition's default.
// Registered as "incremental_vocabulary" (for the VisualVocabulary interface).
//
//   inputs:     FeatureSet with binary descriptors of any length (extract, learn); the first feature set
//               learnt fixes the kind, and feature sets of another kind are refused from then on; a
//               FeatureSet with words (bagOfWords).
//   output:     the FeatureSet with `words` filled: each descriptor's nearest word found within
//               new_word_distance, else an invalid WordId (extract) or a new word whose descriptor is that
//               descriptor (learn); the tf-idf bag of words (count x idf, L1-normalised, sorted by word;
//               invalid words and words of idf 0 are left out).
//   parameters: new_word_distance (0.195, a fraction of the descriptor's bits, in (0, 1]): a descriptor
//               more than round(new_word_distance x bits) + 1 bits from every word makes a new word (the + 1:
//               the search's bound is inclusive, as it was when 50 was chosen for ORB). A fraction,
//               so that one composition carries over between descriptor kinds: 0.195 gives exactly 50 of
//               ORB's 256 bits, ORB-SLAM2's TH_LOW, the distance it accepts for two observations of the same
//               point: a new view of a known point then finds that point's word, while unrelated ORB
//               descriptors (typically 80-128 bits apart) do not merge. Larger values merge distinct
//               points into one word (less discriminative bags), smaller ones create a new word on every
//               view change, so a revisited place shares few words with its first visit.
//               branching (16), leaf_size (128), max_checks (256): the index, below.
//
// Words keep the descriptor that created them and their id (ids are stored in keyframe databases;
// no centroid drift, so a word means the same in every bag computed from it). Document frequencies count,
// per learned feature set, the words it contains; idf = log(N / n_w) over the N learned sets, so a word seen
// in every keyframe weighs 0 and drops out. A bag computed earlier keeps the idf of its time, as a keyframe
// database storing bags does.
//
// Index: a growing hierarchical k-medians tree of the words (OBIndex2 of iBoW-LCD; searched as FLANN's
// hierarchical clustering index). Internal nodes have up to `branching` children, each with a binary
// centroid (the bitwise majority of its words when it was made, then fixed); leaves hold up to `leaf_size`
// words, with a copy of their descriptors stored contiguously for the scan. A new word descends to the leaf
// of the nearest centroid at every level; a leaf that exceeds leaf_size is split by k-medians (k =
// branching; k-means++ seeds from a generator seeded by the node id, 5 Lloyd iterations, then every word
// assigned to its nearest final centroid; empty clusters dropped) into children below it. A query descends
// the same way, scanning the leaf it reaches and queuing every other child it passes by its centroid
// distance; it then descends again from the closest queued node (of any level), and so on until it has
// compared max_checks words (whole leaves, so slightly more). Cost: the centroids on a few paths plus about
// max_checks words, bounded whatever the number of words; memory about 70 bytes per word.
//
// Why: the previous multi-index hashing index assumed uniformly distributed substrings; ORB's are not, so
// its buckets, and its time per keyframe, grew with the vocabulary. A tree adapts to the descriptor
// distribution by construction, and growing it leaf by leaf needs no rebuild. branching 16 and leaf_size
// 128 keep it 3-4 levels deep at 100k words, with leaves of ~20 words, so the budget visits about a dozen
// neighbouring leaves. Every word lies on the greedy path of its own descriptor (centroids never move;
// insertion, splits and queries use the same nearest-centroid rule, ties to the first child), so a learned
// descriptor always finds its own word again (distance 0) and never makes a duplicate of it.
// The approximation: a query whose nearest word lies in a branch the budget does not reach gets a farther
// word or none (extract), or (learn) creates a near-duplicate word. Binary k-medians clusters separate ORB
// descriptors poorly (a centroid is ~90-110 bits from its words), so recall per check is modest; tried and
// rejected: covering-radius pruning (and with it an exact mode) prunes almost nothing in 256-bit space
// (exact search cost as much as brute force), and 2 or 4 trees with other
// seeds searched together gave the same recall per millisecond as one tree with more checks. Raise
// max_checks to trade time for recall (bench/place_recognition_bench times learning and queries). Ties
// between words at the same distance go to the smaller word id among the words compared.
//
// Forgetting (RTAB-Map's dictionary follows working memory): forget() takes a learnt set out of N and its
// words' n_w; a word whose n_w reaches 0 leaves its leaf (the tree keeps its nodes and centroids, so no
// other word's path changes), so extract() no longer finds it and a bag leaves it out; its id is never given
// to another word. relearn() counts a set again and puts its removed words back under their own ids, each
// with the descriptor of the set's first feature quantised to it (within new_word_distance of the word's
// first descriptor: long-term memory stores features, not a dictionary). The idf is then over the sets
// learnt and not forgotten: working memory's locations, as RTAB-Map's. Memory: the index holds the live
// words; 8 bytes per id ever made remain (n_w and the word's leaf).
//
// Versions (as VisualVocabulary requires): learn() is for one writer thread and no other method may run
// during it; version() hands out an immutable copy of the words as they are, which any thread may read.
// The copy shares every index node the writer has not touched since the previous version (nodes are
// copied on write, about a few hundred leaves per learnt keyframe) and copies the document frequencies
// (4 bytes per word), so publishing one per keyframe costs far less than learning it.
//
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "components/place_recognition/visual_vocabulary.hpp"

namespace modslam {

class ComponentRegistry;
class Parameters;

class IncrementalVocabulary : public VisualVocabulary {
 public:
  struct Options {
    double new_word_distance = 0.195;  // fraction of the descriptor's bits
    int branching = 16;                // children of a split leaf
    int leaf_size = 128;               // a leaf holding more words is split
    int max_checks = 256;              // words compared per query (at least)
  };
  // Both throw ConfigError naming the key for new_word_distance outside (0, 1], branching outside
  // [2, 64], leaf_size below branching, max_checks below 1.
  explicit IncrementalVocabulary(const Options& options);
  explicit IncrementalVocabulary(Parameters& parameters);
  ~IncrementalVocabulary() override;

  // Any binary kind: the vocabulary takes the length of the first feature set it learns.
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  // Nearest word found within new_word_distance per descriptor, invalid where there is none; no growth.
  // Throws std::invalid_argument for descriptors that are not binary or not of the kind learnt.
  FeatureSet extract(const FeatureSet& features) override;
  // Grows the vocabulary from `features` (new words, document frequencies), then returns their words.
  FeatureSet learn(const FeatureSet& features) override;
  // See the class comment (forgetting). Both throw std::invalid_argument for a word id never made; forget()
  // also for a set whose words are not all learnt (forgotten twice), relearn() for descriptors of another
  // kind.
  void forget(const FeatureSet& with_words) override;
  void relearn(const FeatureSet& with_words) override;
  // Throws std::invalid_argument for a (valid) word id the vocabulary does not have.
  BowVector bagOfWords(const FeatureSet& with_words) const override;
  std::shared_ptr<const VocabularyVersion> version() override;
  // A version's contents(); throws std::runtime_error for contents of another vocabulary or format, or made
  // with another new_word_distance, std::logic_error once this vocabulary has learnt.
  void restore(const std::vector<std::uint8_t>& contents) override;
  std::size_t wordCount() const override;
  std::string description() const override;

  // log(N / n_w) over the N learned feature sets not forgotten; throws std::invalid_argument for an unknown
  // or forgotten word.
  double idf(WordId word) const;
  std::size_t documentCount() const;
  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

  // A leaf or internal node of the index, and the words of one version (opaque here, in the .cpp).
  struct Node;
  struct Words;

 private:
  // The writer's node `id`, copied first if a published version shares it.
  Node& writableNode(std::uint32_t id);
  void fixKind(const FeatureSet& features);
  void insert(std::uint32_t id, const std::uint8_t* descriptor);
  void remove(std::uint32_t id);
  void split(std::uint32_t leaf);

  Options options_;
  std::unique_ptr<Words> words_;
  // Per node: the writer's own copy, shared with no version (null when a version shares the node).
  std::vector<std::shared_ptr<Node>> owned_;
  // Per word id: the leaf holding it, or none once forgotten (the writer's alone: versions copy none of it).
  std::vector<std::uint32_t> leaf_of_;
  std::shared_ptr<const VocabularyVersion> published_;  // the last version handed out, while still current
};

}  // namespace modslam
