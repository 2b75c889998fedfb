// Stamp association: greedy by |dt| with each stamp used once, strictly within max_dt, order-independent.
#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include <gtest/gtest.h>

#include "services/evaluation/trajectory_association.hpp"

namespace modslam {
namespace {

Trajectory atStamps(const std::vector<double>& stamps) {
  Trajectory trajectory;
  for (double t : stamps)
    trajectory.push_back({t, SE3::identity()});
  return trajectory;
}

std::vector<std::pair<double, double>> stampPairs(const Trajectory& gt, const Trajectory& est,
                                                  const std::vector<AssociatedPair>& pairs) {
  std::vector<std::pair<double, double>> result;
  for (const AssociatedPair& p : pairs)
    result.emplace_back(gt[p.gt_index].stamp, est[p.est_index].stamp);
  return result;
}

TEST(EvaluationAssociation, ClosestPairsWinAndEachStampIsUsedOnce) {
  // |dt|: (1.010, 1.009) 0.001 is taken first, then (1.000, 1.004) 0.004; 1.006 is left over although it is
  // within max_dt of both ground-truth stamps.
  const Trajectory gt = atStamps({1.000, 1.010});
  const Trajectory est = atStamps({1.004, 1.006, 1.009});
  const auto pairs = stampPairs(gt, est, associateByStamp(gt, est, 0.02));
  const std::vector<std::pair<double, double>> expected = {{1.000, 1.004}, {1.010, 1.009}};
  EXPECT_EQ(pairs, expected);
}

TEST(EvaluationAssociation, OffsetsBeyondMaxDtAreNotMatched) {
  const Trajectory gt = atStamps({0.0, 1.0, 2.0, 3.0, 4.0, 5.0});
  const Trajectory est = atStamps({0.0, 1.019, 2.021, 2.981, 3.979, 5.5});
  const auto pairs = stampPairs(gt, est, associateByStamp(gt, est, 0.02));
  const std::vector<std::pair<double, double>> expected = {{0.0, 0.0}, {1.0, 1.019}, {3.0, 2.981}};
  EXPECT_EQ(pairs, expected);

  EXPECT_TRUE(associateByStamp(gt, atStamps({0.5, 1.5, 2.5}), 0.02).empty());
  EXPECT_TRUE(associateByStamp(gt, Trajectory{}, 0.02).empty());
}

// Against the definition evaluated literally (all pairs, sorted, greedy), on jittered 100 Hz ground truth and
// a 30 Hz estimate given in shuffled order: indices refer to the input order, and each index occurs once.
TEST(EvaluationAssociation, MatchesBruteForceDefinitionOnShuffledInput) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);
  std::vector<double> gt_stamps;
  std::vector<double> est_stamps;
  for (int k = 0; k < 500; ++k)
    gt_stamps.push_back(100.0 + 0.01 * k + jitter(rng));
  for (int k = 0; k < 160; ++k)
    est_stamps.push_back(100.0 + k / 30.0 + jitter(rng));
  std::shuffle(est_stamps.begin(), est_stamps.end(), rng);
  const Trajectory gt = atStamps(gt_stamps);
  const Trajectory est = atStamps(est_stamps);
  constexpr double kMaxDt = 0.02;

  std::vector<std::tuple<double, double, double>> candidates;
  for (double a : gt_stamps)
    for (double b : est_stamps)
      if (std::abs(a - b) < kMaxDt) candidates.emplace_back(std::abs(a - b), a, b);
  std::sort(candidates.begin(), candidates.end());
  std::set<double> gt_used;
  std::set<double> est_used;
  std::vector<std::pair<double, double>> expected;
  for (const auto& [dt, a, b] : candidates) {
    if (gt_used.count(a) || est_used.count(b)) continue;
    gt_used.insert(a);
    est_used.insert(b);
    expected.emplace_back(a, b);
  }
  std::sort(expected.begin(), expected.end());

  const auto pairs = associateByStamp(gt, est, kMaxDt);
  EXPECT_EQ(stampPairs(gt, est, pairs), expected);
  EXPECT_GT(pairs.size(), 150u);
  std::set<std::size_t> gt_indices;
  std::set<std::size_t> est_indices;
  for (const AssociatedPair& p : pairs) {
    EXPECT_TRUE(gt_indices.insert(p.gt_index).second);
    EXPECT_TRUE(est_indices.insert(p.est_index).second);
    EXPECT_LT(std::abs(gt[p.gt_index].stamp - est[p.est_index].stamp), kMaxDt);
  }
}

}  // namespace
}  // namespace modslam
