// The interface of role F's visual-word components: quantise binary descriptors into the words of a
// vocabulary and weigh a keyframe's words into a bag-of-words vector. Two kinds sit behind it: a trained
// hierarchical vocabulary loaded from a file (DBoW2 / ORB-SLAM2 formats) and an incremental one that grows
// from the keyframes it is shown (RTAB-Map's approach; needs no file). Place recognition (the keyframe
// database, loop detection, relocalisation) only sees this interface.
//
// Threads: a vocabulary belongs to one thread group (loop closing), which alone calls its methods. Another
// group (tracking, relocalising a lost frame) reads only VocabularyVersions the owner has published: each is
// immutable, so any number of threads may read it while the owner goes on learning.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/entities/feature.hpp"
#include "core/entities/sample.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

// The words of a vocabulary as of one time, immutable: quantise() and bagOfWords() give what the vocabulary
// gave when the version was taken, however much it has learnt since; word ids mean the same in every version.
class VocabularyVersion {
 public:
  virtual ~VocabularyVersion() = default;
  // As VisualVocabulary::extract and bagOfWords, with this version's words and weights.
  virtual FeatureSet quantise(const FeatureSet& features) const = 0;
  virtual BowVector bagOfWords(const FeatureSet& with_words) const = 0;
  virtual std::size_t wordCount() const = 0;
  // What VisualVocabulary::restore() needs to be this version again, for a map file: an incremental
  // vocabulary's words with their document frequencies and index, a trained one's file and checksum.
  virtual std::vector<std::uint8_t> contents() const = 0;
};

class VisualVocabulary : public FComponent<FeatureSet> {
 public:
  // A copy of `features` with `words` filled, one per keypoint: the nearest word of each descriptor.
  // Throws std::invalid_argument for descriptors the vocabulary does not understand (see
  // descriptorRefusal()).
  FeatureSet extract(const FeatureSet& features) override = 0;

  // Like extract(), for a keyframe that becomes part of the database: an incremental vocabulary first grows
  // from it (new words for descriptors far from every word, document frequencies). A trained vocabulary only
  // quantises.
  virtual FeatureSet learn(const FeatureSet& features) = 0;
  // A learnt feature set (`with_words` as learn() returned it) leaves the vocabulary's documents: a
  // location transferred to long-term memory, or merged into another by rehearsal. An incremental
  // vocabulary lowers its words' document frequencies and removes each word no remaining document holds
  // (RTAB-Map's dictionary, whose words leave with their last signature), so that it stays as bounded as
  // working memory. A trained vocabulary keeps its words and weights.
  virtual void forget(const FeatureSet& with_words) = 0;
  // A feature set forgotten earlier is learnt again with the words it has (a location retrieved from
  // long-term memory): an incremental vocabulary counts it again and brings back, under their ids, the words
  // removed since. A trained vocabulary does nothing.
  virtual void relearn(const FeatureSet& with_words) = 0;

  // The tf-idf bag of words of a feature set whose `words` are filled, L1-normalised, sorted by word.
  virtual BowVector bagOfWords(const FeatureSet& with_words) const = 0;

  // The words as they are now, for other threads to read (see above). Cheap when nothing was learnt since
  // the previous call (the same version again).
  virtual std::shared_ptr<const VocabularyVersion> version() = 0;

  // Becomes the vocabulary a VocabularyVersion::contents() describes (a loaded map's), before it learns
  // anything; throws std::runtime_error saying why contents of another kind, format or file are refused.
  virtual void restore(const std::vector<std::uint8_t>& contents) = 0;

  virtual std::size_t wordCount() const = 0;
  virtual std::string description() const = 0;  // for logs: kind, size, source file
};

// The tf-idf bag of words of `words` (word ids, any order, repeats counted): term frequency times
// idf(word), L1-normalised, sorted by word; words whose weight is not positive are left out.
BowVector tfIdfBag(std::vector<std::uint32_t> words, const std::function<double(std::uint32_t)>& idf);

// DBoW2's L1 score of two L1-normalised bag-of-words vectors: 1 - 0.5 * |a - b|_1, in [0, 1] (1: identical).
double bowScore(const BowVector& a, const BowVector& b);

}  // namespace modslam
