// Vocabulary training (role F support, used by modslam_vocab): builds a HierarchicalVocabulary from the
// binary descriptors of a set of training images (any length: ORB's 32 bytes, BRISK's 64, AKAZE's 61, ...),
// the way DBoW2 trains the vocabularies ORB-SLAM2 ships.
//
//   inputs:     one N x B CV_8UC1 descriptor matrix per training image, B the same for all.
//   output:     a HierarchicalVocabulary of branching k and depth L whose words carry idf weights, over
//               B-byte descriptors.
//   options:    k (10), levels (6), seed (1), max_iterations (10).
//
// Hierarchical k-means: the descriptors of a node are split into k clusters, seeded by k-means++ (the first
// centre uniform, each next one drawn with probability proportional to the squared Hamming distance to the
// nearest centre so far) and refined by Lloyd iterations with binary centroids: a bit is set when more than
// half of the cluster's descriptors have it (the mean of binary vectors rounded, DBoW2's choice). Iterations
// stop when no assignment changes or after max_iterations (the assignments barely move after a few, and
// every level repeats the work over all descriptors). A node with at most k distinct descriptors gets one
// child per distinct descriptor; a node at depth L, or holding one distinct descriptor, is a leaf: a word.
// Nodes are numbered breadth first, so parents come before children and the words follow node order.
// Weights: idf = log(N / n_w) with N the training images (each one document) and n_w those with a
// descriptor quantised to w by the finished tree; a word none reaches (quantisation descends greedily, so a
// leaf's own training descriptors can end elsewhere) is weighed as if one image had it.
// Deterministic given the seed: the random draws use std::mt19937_64's raw output only (its sequence is
// fixed by the standard; the distributions are not).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "components/place_recognition/hierarchical_vocabulary.hpp"

namespace modslam {

struct VocabularyTrainingOptions {
  int k = 10;
  int levels = 6;
  std::uint64_t seed = 1;
  int max_iterations = 10;
};

// Throws std::invalid_argument for options out of range (k < 2, levels < 1, max_iterations < 1),
// descriptors that are not CV_8UC1 rows of the first image's length, or no descriptor at all. `source` names
// the result in messages and description().
HierarchicalVocabulary trainVocabulary(const std::vector<cv::Mat>& image_descriptors,
                                       const VocabularyTrainingOptions& options,
                                       const std::string& source = "trained vocabulary");

}  // namespace modslam
