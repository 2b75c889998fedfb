#include "components/loop_closing/bayes_loop_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/visual_vocabulary.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

// Synthetic appearance: places drawn from a small vocabulary, each sharing some words with the one before
// (consecutive views overlap), revisits a noisy copy of the place they revisit (30 % of its words lost).
// Unrelated places share ~6 words of 50, so their scores cluster as a real vocabulary's common words make
// them cluster; far sparser words (2 of 30) make lone lucky matches stand out and give false hypotheses.
constexpr std::uint32_t kVocabulary = 400;
constexpr int kPlaceWords = 50;
constexpr int kSharedWithPrevious = 15;
constexpr int kReplacedOnRevisit = 15;

BowVector normalised(std::vector<std::pair<WordId, float>> entries) {
  std::sort(entries.begin(), entries.end());
  double total = 0;
  for (const auto& e : entries)
    total += e.second;
  for (auto& e : entries)
    e.second = static_cast<float>(e.second / total);
  return entries;
}

class Appearance {
 public:
  explicit Appearance(unsigned seed) : rng_(seed) {}

  BowVector nextPlace() {
    std::vector<std::pair<WordId, float>> entries;
    std::set<WordId> used;
    if (!places_.empty()) {
      BowVector previous = places_.back();
      std::shuffle(previous.begin(), previous.end(), rng_);
      for (int i = 0; i < kSharedWithPrevious; ++i) {
        entries.emplace_back(previous[i].first, weight());
        used.insert(previous[i].first);
      }
    }
    addFresh(entries, used, kPlaceWords - int(entries.size()));
    places_.push_back(normalised(std::move(entries)));
    return places_.back();
  }

  // Place `k` seen again: some words lost and others seen instead, the weights a little off.
  BowVector revisit(std::size_t k) {
    BowVector seen = places_.at(k);
    std::shuffle(seen.begin(), seen.end(), rng_);
    seen.resize(seen.size() - kReplacedOnRevisit);
    std::set<WordId> used;
    std::uniform_real_distribution<float> jitter(0.8f, 1.2f);
    for (auto& e : seen) {
      used.insert(e.first);
      e.second *= jitter(rng_);
    }
    std::vector<std::pair<WordId, float>> entries(seen.begin(), seen.end());
    addFresh(entries, used, kReplacedOnRevisit);
    return normalised(std::move(entries));
  }

 private:
  float weight() { return std::uniform_real_distribution<float>(0.5f, 1.5f)(rng_); }
  void addFresh(std::vector<std::pair<WordId, float>>& entries, std::set<WordId>& used, int count) {
    std::uniform_int_distribution<std::uint32_t> word(0, kVocabulary - 1);
    while (count > 0) {
      const WordId w(word(rng_));
      if (!used.insert(w).second) continue;
      entries.emplace_back(w, weight() / float(kPlaceWords));
      --count;
    }
  }

  std::mt19937 rng_;
  std::vector<BowVector> places_;
};

// Ids with gaps, as a working memory that transferred and merged locations holds them.
SampleId idOf(std::size_t index) {
  return SampleId(1000 + 7 * index);
}
std::size_t indexOf(SampleId id) {
  return (id.value - 1000) / 7;
}

std::shared_ptr<const MemoryLocation> location(SampleId id, BowVector bow) {
  auto l = std::make_shared<MemoryLocation>();
  l->sample.id = id;
  l->sample.bow = std::move(bow);
  return l;
}

MemoryLink link(SampleId from, SampleId to, MemoryLink::Kind kind = MemoryLink::Kind::kOdometry) {
  return {from, to, kind, 0, SE3(), std::nullopt};
}

// Adds the next location of the trajectory, linked by odometry to the one before.
void append(WorkingMemory& memory, SampleId id, BowVector bow) {
  if (memory.newest.valid()) memory.links.push_back(link(memory.newest, id));
  memory.locations[id] = location(id, std::move(bow));
  memory.newest = id;
}

// Loop detection over `memory` as the memory group runs it: C3 over a place index of working memory's bags
// (inverted_index_keyframe_store, inverted_index_lookup).
CorrespondenceSet<C6SampleSample> detect(BayesLoopDetector& detector, const WorkingMemory& memory,
                                         SampleId current) {
  KeyframeIndexStore store;
  KeyframeIndexChange change;
  for (const auto& [id, location] : memory.locations)
    change.added.push_back({id, location->sample.bow});
  store.apply(change);
  const auto index = store.snapshot();
  InvertedIndexLookup lookup;
  return detector.match({&memory, current, &index->value, &lookup});
}

double totalProbability(const BayesLoopDetector& detector) {
  double total = detector.lastIteration().virtual_probability;
  for (const auto& [id, p] : detector.posterior())
    total += p;
  return total;
}

// A first pass over `places` new places (ids idOf(0..places-1)), checked to give no hypothesis.
void firstPass(BayesLoopDetector& detector, WorkingMemory& memory, Appearance& appearance,
               std::size_t places) {
  for (std::size_t i = 0; i < places; ++i) {
    append(memory, idOf(i), appearance.nextPlace());
    EXPECT_TRUE(detect(detector, memory, idOf(i)).empty()) << "new place " << i;
  }
}

// Revisit frames get ids after the first pass's, in the order they are appended.
struct Revisit {
  WorkingMemory& memory;
  Appearance& appearance;
  std::size_t next_index;
  SampleId operator()(std::size_t place) {
    const SampleId id = idOf(next_index++);
    append(memory, id, appearance.revisit(place));
    return id;
  }
};

TEST(BayesLoopDetector, AFirstPassGivesNoHypothesisAndTheVirtualPlaceDominates) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    Appearance appearance(seed);
    BayesLoopDetector detector(BayesLoopDetector::Options{});
    WorkingMemory memory;
    for (std::size_t i = 0; i < 80; ++i) {
      append(memory, idOf(i), appearance.nextPlace());
      EXPECT_TRUE(detect(detector, memory, idOf(i)).empty()) << "seed " << seed << ", place " << i;
      const auto& it = detector.lastIteration();
      // The current location and the 10 before it are not candidates.
      EXPECT_EQ(it.candidates, i > 10 ? i - 10 : 0);
      EXPECT_GT(it.virtual_probability, 0.75) << "seed " << seed << ", place " << i;
      EXPECT_GT(it.virtual_probability, 5 * it.highest_probability) << "seed " << seed << ", place " << i;
      EXPECT_LT(it.highest_probability, 0.11) << "seed " << seed << ", place " << i;
      EXPECT_NEAR(totalProbability(detector), 1.0, 1e-12);
    }
  }
}

TEST(BayesLoopDetector, ARevisitIsFoundWithinAFewFramesAndFollowedAlongThePath) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    Appearance appearance(seed);
    BayesLoopDetector detector(BayesLoopDetector::Options{});
    WorkingMemory memory;
    firstPass(detector, memory, appearance, 60);
    Revisit revisit{memory, appearance, 60};
    std::optional<std::size_t> first_found;
    for (std::size_t place = 20; place < 32; ++place) {
      const SampleId current = revisit(place);
      const auto hypotheses = detect(detector, memory, current);
      const auto& it = detector.lastIteration();
      if (!first_found && hypotheses.empty()) continue;
      if (!first_found) first_found = place;
      ASSERT_EQ(hypotheses.size(), 1u) << "seed " << seed << ", revisiting " << place;
      const C6SampleSample& h = hypotheses.items[0];
      EXPECT_EQ(h.from, current);
      EXPECT_EQ(h.kind, C6SampleSample::Kind::kLoopHypothesis);
      EXPECT_FALSE(h.T_from_to.has_value());
      EXPECT_LE(std::abs(double(indexOf(h.to)) - double(place)), 1.0) << "seed " << seed << ", " << place;
      EXPECT_GT(h.weight, 0.11);
      EXPECT_EQ(h.weight, it.highest_probability);
      EXPECT_EQ(h.to, it.highest);
    }
    ASSERT_TRUE(first_found.has_value()) << "seed " << seed << ": the revisit was never found";
    EXPECT_LE(*first_found, 23u) << "seed " << seed << ": found only at the revisit of " << *first_found;
  }
}

TEST(BayesLoopDetector, TheRecentWindowIsNeitherScoredNorAHypothesisEvenWhenIdentical) {
  Appearance appearance(7);
  BayesLoopDetector detector(BayesLoopDetector::Options{});
  WorkingMemory memory;
  firstPass(detector, memory, appearance, 40);
  // The robot stands still: ten identical locations (no rehearsal merges them here).
  const BowVector still = appearance.nextPlace();
  std::set<SampleId> identical;
  for (std::size_t i = 40; i < 50; ++i) {
    append(memory, idOf(i), still);
    identical.insert(idOf(i));
    EXPECT_TRUE(detect(detector, memory, idOf(i)).empty()) << i;
    EXPECT_EQ(detector.lastIteration().candidates, memory.locations.size() - 11);
    for (const auto& [id, p] : detector.posterior())
      EXPECT_FALSE(identical.count(id)) << "recent location " << id.value << " is in the posterior";
    EXPECT_FALSE(identical.count(detector.lastIteration().highest));
  }

  // With a window of 3 the same frames are a revisit of the oldest of them, once they leave it.
  BayesLoopDetector short_window(BayesLoopDetector::Options{.recent_excluded = 3});
  WorkingMemory again;
  Appearance same(7);
  firstPass(short_window, again, same, 40);
  const BowVector still_again = same.nextPlace();
  std::size_t found = 0;
  for (std::size_t i = 40; i < 50; ++i) {
    append(again, idOf(i), still_again);
    const auto hypotheses = detect(short_window, again, idOf(i));
    for (const auto& h : hypotheses) {
      EXPECT_GE(indexOf(h.to), 40u);
      EXPECT_LT(indexOf(h.to), i - 3) << "a hypothesis in the window";
      ++found;
    }
  }
  EXPECT_GT(found, 0u);
}

TEST(BayesLoopDetector, TransferredLocationsLeaveThePosteriorAndRetrievedOnesRejoinIt) {
  Appearance appearance(11);
  BayesLoopDetector detector(BayesLoopDetector::Options{});
  WorkingMemory memory;
  firstPass(detector, memory, appearance, 60);
  Revisit revisit{memory, appearance, 60};
  for (std::size_t place = 20; place < 24; ++place)
    detect(detector, memory, revisit(place));
  ASSERT_LE(std::abs(double(indexOf(detector.lastIteration().highest)) - 23.0), 1.0);

  // Memory management transfers places 16..30 (the peak and its neighbourhood) to long-term memory.
  std::vector<std::shared_ptr<const MemoryLocation>> transferred;
  std::vector<MemoryLink> their_links;
  std::set<SampleId> gone;
  for (std::size_t place = 16; place <= 30; ++place) {
    transferred.push_back(memory.locations.at(idOf(place)));
    gone.insert(idOf(place));
    memory.locations.erase(idOf(place));
  }
  std::erase_if(memory.links, [&](const MemoryLink& l) {
    const bool touches = gone.count(l.from) || gone.count(l.to);
    if (touches) their_links.push_back(l);
    return touches;
  });
  detect(detector, memory, revisit(24));
  for (const auto& [id, p] : detector.posterior())
    EXPECT_FALSE(gone.count(id)) << "transferred location " << id.value << " is still in the posterior";
  EXPECT_EQ(detector.posterior().size(), memory.locations.size() - 11);
  EXPECT_NEAR(totalProbability(detector), 1.0, 1e-12);

  // Retrieval brings them back with their links: they get mass again, and the path is found again.
  for (const auto& l : transferred)
    memory.locations[l->sample.id] = l;
  memory.links.insert(memory.links.end(), their_links.begin(), their_links.end());
  detect(detector, memory, revisit(25));
  for (const SampleId id : gone) {
    ASSERT_TRUE(detector.posterior().count(id)) << "retrieved location " << id.value << " is not a candidate";
    EXPECT_GT(detector.posterior().at(id), 0.0);
  }
  EXPECT_NEAR(totalProbability(detector), 1.0, 1e-12);
  std::size_t found = 0;
  for (std::size_t place = 26; place < 32; ++place) {
    for (const auto& h : detect(detector, memory, revisit(place))) {
      EXPECT_LE(std::abs(double(indexOf(h.to)) - double(place)), 1.0) << place;
      ++found;
    }
  }
  EXPECT_GT(found, 0u);
}

TEST(BayesLoopDetector, ThePredictionSpreadsAPeakToItsGraphNeighboursBeforeAnyEvidence) {
  Appearance appearance(5);
  BayesLoopDetector detector(BayesLoopDetector::Options{});
  WorkingMemory memory;
  firstPass(detector, memory, appearance, 60);
  Revisit revisit{memory, appearance, 60};
  for (std::size_t place = 30; place < 34; ++place)
    detect(detector, memory, revisit(place));
  const SampleId peak = detector.lastIteration().highest;
  ASSERT_LE(std::abs(double(indexOf(peak)) - 33.0), 1.0);
  const std::map<SampleId, double> before = detector.posterior();

  // A frame of words no location has: every score is 0, no spread, so only the prediction acts.
  BowVector unseen;
  for (std::uint32_t w = 0; w < kPlaceWords; ++w)
    unseen.emplace_back(WordId(kVocabulary + w), 1.0f / kPlaceWords);
  append(memory, idOf(64), unseen);
  EXPECT_TRUE(detect(detector, memory, idOf(64)).empty());
  EXPECT_EQ(detector.lastIteration().score_std, 0.0);
  const std::map<SampleId, double>& after = detector.posterior();
  EXPECT_LT(after.at(peak), before.at(peak));
  for (std::size_t hops = 1; hops <= 3; ++hops) {
    const SampleId ahead = idOf(indexOf(peak) + hops);
    EXPECT_GT(after.at(ahead), before.at(ahead)) << hops << " hops ahead of the peak";
  }
  // Far from the peak only the virtual place's share flows in: a location there barely changes.
  const SampleId far = idOf(5);
  EXPECT_NEAR(after.at(far), before.at(far), 0.01 * before.at(peak));
}

// The transition model of the header, by hand on a chain A - B - C (and C - X, the current location), with
// neighbourhood 1 and sigma such that w(1) = 0.5: W = 1.5, so a chain's end keeps 0.9 / 1.5 = 0.6 and gives
// 0.3; B, between two, scales 0.6 + 0.3 + 0.3 = 1.2 down to 0.9: keeps 0.45, gives 0.225 to each.
TEST(BayesLoopDetector, ThePredictionIsTheDocumentedTransitionModel) {
  BayesLoopDetector detector(BayesLoopDetector::Options{
      .recent_excluded = 0, .neighbourhood = 1, .neighbour_sigma = 1 / std::sqrt(2 * std::log(2.0))});
  const SampleId a(1), b(5), c(9), x(20);
  WorkingMemory memory;
  append(memory, a, {{WordId(1), 1.0f}});
  append(memory, b, {{WordId(2), 1.0f}});
  append(memory, c, {{WordId(3), 1.0f}});
  append(memory, x, {{WordId(99), 1.0f}});  // shares nothing: no spread, prediction only

  EXPECT_TRUE(detect(detector, memory, x).empty());
  // From P = {v: 1}: v keeps 0.9 and gives 0.1 / 3 to each location.
  EXPECT_NEAR(detector.lastIteration().virtual_probability, 0.9, 1e-12);
  for (const SampleId id : {a, b, c})
    EXPECT_NEAR(detector.posterior().at(id), 0.1 / 3, 1e-12);

  EXPECT_TRUE(detect(detector, memory, x).empty());
  // v: 0.9 * 0.9 + 0.1 * 0.1; A: 0.9 * 0.1 / 3 + (0.6 + 0.225) / 30; B: 0.03 + (0.3 + 0.45 + 0.3) / 30.
  EXPECT_NEAR(detector.lastIteration().virtual_probability, 0.82, 1e-12);
  EXPECT_NEAR(detector.posterior().at(a), 0.0575, 1e-12);
  EXPECT_NEAR(detector.posterior().at(b), 0.065, 1e-12);
  EXPECT_NEAR(detector.posterior().at(c), 0.0575, 1e-12);
}

// The default model's column of one location, read off by giving it all the locations' mass: on the first
// call it is the only candidate (0.1 of the mass, v 0.9), on the second its neighbours are back in working
// memory (retrieved) and get 0.9 * 0.1 / |H| from v plus 0.1 times their share of it.
std::map<SampleId, double> sharesOf(SampleId centre, const std::vector<SampleId>& chain) {
  BayesLoopDetector detector(BayesLoopDetector::Options{.recent_excluded = 0});
  const SampleId x(500);
  WorkingMemory memory;
  memory.locations[centre] = location(centre, {{WordId(1), 1.0f}});
  memory.locations[x] = location(x, {{WordId(99), 1.0f}});  // shares nothing: prediction only
  detect(detector, memory, x);
  for (std::size_t i = 0; i < chain.size(); ++i) {
    memory.locations[chain[i]] = location(chain[i], {{WordId(2 + i), 1.0f}});
    if (i > 0) memory.links.push_back(link(chain[i - 1], chain[i]));
  }
  detect(detector, memory, x);
  EXPECT_NEAR(detector.lastIteration().virtual_probability, 0.9 * 0.9 + 0.1 * 0.1, 1e-12);
  std::map<SampleId, double> shares;
  for (const auto& [id, p] : detector.posterior())
    shares[id] = (p - 0.9 * 0.1 / double(chain.size())) / 0.1;
  return shares;
}

TEST(BayesLoopDetector, TheDefaultTransitionSpreadsAsRtabmapsPredictionLc) {
  std::vector<SampleId> chain;
  for (std::uint64_t i = 0; i < 9; ++i)
    chain.push_back(SampleId(10 * i));

  // At a chain's end: Bayes/PredictionLC's "0.1 0.36 0.30 0.16 0.062 0.0151" after the virtual place's 0.1.
  const std::vector<SampleId> from_end(chain.begin() + 4, chain.end());
  auto shares = sharesOf(chain[4], from_end);
  const double at_end[] = {0.36, 0.30, 0.16, 0.062, 0.0151};
  for (int d = 0; d <= 4; ++d)
    EXPECT_NEAR(shares.at(chain[4 + d]), at_end[d], 0.0055) << d << " hops from a chain's end";

  // Inside a chain, four neighbours on either side: scaled down to 0.9 in all.
  shares = sharesOf(chain[4], chain);
  const double inside[] = {0.2254, 0.1854, 0.1032, 0.0388, 0.0099};
  for (int d = 0; d <= 4; ++d) {
    EXPECT_NEAR(shares.at(chain[4 + d]), inside[d], 1e-4) << d << " hops inside a chain";
    EXPECT_NEAR(shares.at(chain[4 - d]), inside[d], 1e-4) << d << " hops inside a chain";
  }

  // With one neighbour left, it keeps its share and the missing ones' stays at the location.
  shares = sharesOf(chain[4], {chain[4], chain[5]});
  EXPECT_NEAR(shares.at(chain[5]), 0.2965, 1e-4);
  EXPECT_NEAR(shares.at(chain[4]), 0.9 - 0.2965, 1e-4);
}

// Scores 0.5, 0, 0 for A, B, C (no links, so no spreading with neighbourhood 0).
TEST(BayesLoopDetector, TheLikelihoodIsRtabmapsNormalisationByMeanAndDeviation) {
  BayesLoopDetector detector(BayesLoopDetector::Options{.recent_excluded = 0, .neighbourhood = 0});
  const SampleId a(3), b(4), c(8), x(12);
  WorkingMemory memory;
  memory.locations[a] = location(a, {{WordId(1), 0.5f}, {WordId(3), 0.5f}});
  memory.locations[b] = location(b, {{WordId(4), 1.0f}});
  memory.locations[c] = location(c, {{WordId(5), 1.0f}});
  memory.locations[x] = location(x, {{WordId(1), 0.5f}, {WordId(2), 0.5f}});
  detect(detector, memory, x);

  const double mean = 0.5 / 3;
  const double sigma = std::sqrt((std::pow(0.5 - mean, 2) + 2 * mean * mean) / 3);
  const auto& it = detector.lastIteration();
  EXPECT_NEAR(it.score_mean, mean, 1e-12);
  EXPECT_NEAR(it.score_std, sigma, 1e-12);
  ASSERT_GT(0.5, mean + sigma);
  // Prediction from P = {v: 1}: v 0.9, each location 0.1 / 3; then A by (0.5 - sigma) / mean, v by
  // mean / sigma + 1, B and C by 1.
  const double pv = 0.9 * (mean / sigma + 1);
  const double pa = 0.1 / 3 * (0.5 - sigma) / mean;
  const double pb = 0.1 / 3;
  const double total = pv + pa + 2 * pb;
  EXPECT_NEAR(it.virtual_probability, pv / total, 1e-9);
  EXPECT_NEAR(detector.posterior().at(a), pa / total, 1e-9);
  EXPECT_NEAR(detector.posterior().at(b), pb / total, 1e-9);
  EXPECT_NEAR(detector.posterior().at(c), pb / total, 1e-9);
  EXPECT_EQ(it.highest, a);
  EXPECT_NEAR(it.highest_probability, pa / total, 1e-9);
}

TEST(BayesLoopDetector, AnAcceptedLoopKeepsThePosteriorUnlessAskedToReset) {
  Appearance appearance(3);
  BayesLoopDetector keep(BayesLoopDetector::Options{});
  BayesLoopDetector reset(BayesLoopDetector::Options{.reset_after_loop = true});
  WorkingMemory memory;
  for (std::size_t i = 0; i < 60; ++i) {
    append(memory, idOf(i), appearance.nextPlace());
    detect(keep, memory, idOf(i));
    detect(reset, memory, idOf(i));
  }
  Revisit revisit{memory, appearance, 60};
  std::size_t place = 20;
  std::optional<C6SampleSample> found;
  for (; place < 30 && !found; ++place) {
    const SampleId current = revisit(place);
    const auto kept = detect(keep, memory, current);
    const auto reset_too = detect(reset, memory, current);
    ASSERT_EQ(kept.size(), reset_too.size());
    if (!kept.empty()) found = kept.items[0];
  }
  ASSERT_TRUE(found.has_value());

  // Verification rejected that hypothesis: no link, so the next frame's filters are still the same.
  const SampleId accepted = revisit(place++);
  detect(keep, memory, accepted);
  detect(reset, memory, accepted);
  EXPECT_EQ(keep.posterior(), reset.posterior());

  // It accepted this frame's hypothesis: the loop link from it is in working memory at the next call.
  memory.links.push_back(link(accepted, keep.lastIteration().highest, MemoryLink::Kind::kLoopConstraint));
  const SampleId next = revisit(place);
  const auto kept = detect(keep, memory, next);
  detect(reset, memory, next);
  BayesLoopDetector fresh(BayesLoopDetector::Options{});
  detect(fresh, memory, next);
  EXPECT_EQ(reset.posterior(), fresh.posterior());
  EXPECT_EQ(reset.lastIteration().virtual_probability, fresh.lastIteration().virtual_probability);
  // Kept, the mass flows along the revisited path and the next place is a hypothesis at once.
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_LE(std::abs(double(indexOf(kept.items[0].to)) - double(place)), 1.0);
  EXPECT_LT(keep.lastIteration().virtual_probability, reset.lastIteration().virtual_probability);
}

TEST(BayesLoopDetector, RejectsAMissingMemoryCurrentLocationOrPlaceIndex) {
  BayesLoopDetector detector(BayesLoopDetector::Options{});
  WorkingMemory memory;
  append(memory, SampleId(1), {{WordId(1), 1.0f}});
  EXPECT_THROW(detector.match({nullptr, SampleId(1)}), std::invalid_argument);
  EXPECT_THROW(detector.match({&memory, SampleId(1)}), std::invalid_argument);  // no index, no C3 lookup
  EXPECT_THROW(detect(detector, memory, SampleId(2)), std::invalid_argument);
  EXPECT_TRUE(detect(detector, memory, SampleId(1)).empty());
  EXPECT_EQ(detector.lastIteration().candidates, 0u);
  EXPECT_EQ(detector.lastIteration().virtual_probability, 1.0);
  EXPECT_FALSE(detector.lastIteration().highest.valid());
}

// The likelihood's scores come through C3 (the shared words only) yet are bowScore against every location:
// the same figures as scoring each bag in full.
TEST(BayesLoopDetector, ScoresThroughTheSharedWordsEqualTheFullL1Scores) {
  Appearance appearance(7);
  WorkingMemory memory;
  std::vector<BowVector> bags;
  for (int i = 0; i < 30; ++i) {
    bags.push_back(appearance.nextPlace());
    append(memory, idOf(i), bags.back());
  }
  const BowVector revisit = appearance.revisit(12);
  append(memory, idOf(30), revisit);
  BayesLoopDetector detector(BayesLoopDetector::Options{.recent_excluded = 0});
  detect(detector, memory, idOf(30));
  double mean = 0;
  for (const BowVector& bag : bags)
    mean += bowScore(revisit, bag);
  mean /= double(bags.size());
  double variance = 0;
  for (const BowVector& bag : bags)
    variance += (bowScore(revisit, bag) - mean) * (bowScore(revisit, bag) - mean);
  EXPECT_DOUBLE_EQ(detector.lastIteration().score_mean, mean);
  EXPECT_DOUBLE_EQ(detector.lastIteration().score_std, std::sqrt(variance / double(bags.size())));
}

TEST(BayesLoopDetector, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml :
       {"{loop_threshold: 0}", "{loop_threshold: 1}", "{recent_excluded: -1}", "{virtual_place_prior: 1}",
        "{new_place_probability: 0}", "{neighbourhood: -2}", "{neighbour_sigma: 0}"}) {
    Parameters parameters(YAML::Load(yaml), "loop_closing.detector");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      BayesLoopDetector detector(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("loop_closing.detector." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(BayesLoopDetector(BayesLoopDetector::Options{.virtual_place_prior = 0}), ConfigError);
}

TEST(BayesLoopDetector, IsBuiltFromACompositionByName) {
  using Interface = CComponent<MemoryLoopDetectionInput, C6SampleSample>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "bayes_loop_detector"), names.end());

  auto composition = Composition::parse(R"(
loop_closing:
  detector:
    component: bayes_loop_detector
    params: {loop_threshold: 0.2, recent_excluded: 5, virtual_place_prior: 0.8, new_place_probability: 0.2,
             neighbourhood: 3, neighbour_sigma: 1.0, reset_after_loop: true}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("loop_closing", "detector"));
  auto* detector = dynamic_cast<BayesLoopDetector*>(component.get());
  ASSERT_NE(detector, nullptr);
  EXPECT_EQ(detector->options().loop_threshold, 0.2);
  EXPECT_EQ(detector->options().recent_excluded, 5);
  EXPECT_EQ(detector->options().virtual_place_prior, 0.8);
  EXPECT_EQ(detector->options().new_place_probability, 0.2);
  EXPECT_EQ(detector->options().neighbourhood, 3);
  EXPECT_EQ(detector->options().neighbour_sigma, 1.0);
  EXPECT_TRUE(detector->options().reset_after_loop);

  auto misspelt = Composition::parse(
      "loop_closing:\n  detector: {component: bayes_loop_detector, params: {loop_thr: 0.2}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("loop_closing", "detector")), ConfigError);
}

}  // namespace
}  // namespace modslam
