// The six correspondence types of the framework, as distinct types so that a C2 set cannot be passed where
// a C6 is expected. A C component declares the one type it outputs: CorrespondenceSet<C2FeatureLandmark>, ...
#pragma once

#include <optional>
#include <vector>

#include "core/entities/ids.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

enum class CorrespondenceType { kC1, kC2, kC3, kC4, kC5, kC6 };

// C1 feature-feature: a descriptor match between two feature sets (two frames, or left/right of a stereo
// pair). `query` indexes the first set, `train` the second.
struct C1FeatureFeature {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC1;
  FeatureIndex query = 0;
  FeatureIndex train = 0;
  float descriptor_distance = 0;
};

// C2 feature-landmark: a feature of the current frame is an observation of a landmark.
struct C2FeatureLandmark {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC2;
  FeatureIndex feature = 0;
  LandmarkId landmark;
  float descriptor_distance = 0;
};

// C3 feature-sample: a feature's visual word occurs in a stored sample (inverted index entries).
struct C3FeatureSample {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC3;
  WordId word;
  SampleId sample;
};

// C4 landmark-landmark: two landmarks are the same physical point; `replaced` is merged into `kept`.
struct C4LandmarkLandmark {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC4;
  LandmarkId kept;
  LandmarkId replaced;
};

// C5 landmark-sample: a stored sample observes a landmark with one of its features.
struct C5LandmarkSample {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC5;
  LandmarkId landmark;
  SampleId sample;
  FeatureIndex feature = 0;
};

// C6 sample-sample: a link between two moments. A hypothesis (loop candidate) has no transform; a constraint
// carries T_from_to and its covariance.
struct C6SampleSample {
  static constexpr CorrespondenceType kType = CorrespondenceType::kC6;
  enum class Kind { kOdometry, kCovisibility, kSpanningTree, kLoopHypothesis, kLoopConstraint };
  SampleId from;
  SampleId to;
  Kind kind = Kind::kCovisibility;
  double weight = 0;  // covisibility: shared landmarks; hypothesis: similarity score
  std::optional<SE3> T_from_to;
  std::optional<Matrix6d> covariance;
};

template <class Correspondence>
struct CorrespondenceSet {
  static constexpr CorrespondenceType kType = Correspondence::kType;
  std::vector<Correspondence> items;

  std::size_t size() const { return items.size(); }
  bool empty() const { return items.empty(); }
  auto begin() const { return items.begin(); }
  auto end() const { return items.end(); }
};

}  // namespace modslam
