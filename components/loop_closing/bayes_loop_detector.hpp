// BayesLoopDetector — role C (C6 sample-sample, hypotheses): RTAB-Map's loop-closure detection, a discrete
// Bayes filter over the locations of working memory. Registered as "bayes_loop_detector".
//
//   input:      MemoryLoopDetectionInput: a working-memory version holding the current location, and its id;
//               a place-recognition index (KeyframeIndex) of working memory's bags and the C3 lookup over it
//               (memory.database and memory.database_query: the classes of the ORB-SLAM2-style
//               composition's keyframe database and its lookup).
//   output:     CorrespondenceSet<C6SampleSample>: empty, or one kLoopHypothesis {from = current, to = the
//               most probable location, weight = its posterior} when that posterior exceeds loop_threshold.
//               No transform: verifying it is another component's job.
//   parameters: loop_threshold (0.11, RTAB-Map's Rtabmap/LoopThr), recent_excluded (10: Mem/STMSize),
//               virtual_place_prior (0.9: Bayes/VirtualPlacePriorThr), new_place_probability (0.1),
//               neighbourhood (4 hops), neighbour_sigma (1.6 hops), reset_after_loop (false). The defaults
//               of new_place_probability, neighbourhood and neighbour_sigma give Bayes/PredictionLC's
//               default "0.1 0.36 0.30 0.16 0.062 0.0151 ..." to within 0.005 (the transition model below).
//   state:      the posterior over the previous call's candidates and the virtual place ("a location never
//               seen"), keyed by id. It is this component's own: never stored, no id is assumed dense.
//   threads:    not thread-safe; one thread (loop closing) calls match().
//
// One call, with H the candidates (every location of working memory except the current one and the
// recent_excluded largest ids besides it: RTAB-Map's short-term memory, too alike the current one to count)
// and v the virtual place:
//  1. Membership. The previous posterior P is restricted to H: locations that left working memory take
//     their mass with them, locations that joined H (out of the recent window, or retrieved from long-term
//     memory) start at 0 and get what the prediction gives them. Before the first call P = {v: 1}: the only
//     places seen so far are new ones.
//  2. Prediction Q = T P, each column of T summing to 1:
//       v -> v             virtual_place_prior                (rho)
//       v -> i             (1 - rho) / |H|                    how a location new to H gets its first mass
//       j -> v             new_place_probability              (lambda: the robot leaves the mapped places)
//       j -> i             (1 - lambda) w(d) / W, for i in H at d <= D = neighbourhood hops from j along
//                          the links of working memory (any kind; paths may cross locations outside H),
//                          i = j at d = 0; w(d) = exp(-d^2 / (2 neighbour_sigma^2)), W = sum of w(0..D)
//     W is a chain's end (one neighbour per hop): where more neighbours share, as inside a chain, the shares
//     are scaled down to sum to 1 - lambda; where fewer (the ends of working memory, a neighbour in the
//     recent window or transferred), what the missing ones would have had stays at j, so a neighbour never
//     gains from another one being gone. With the defaults a location inside a chain keeps 0.225 and
//     gives 0.185, 0.103, 0.039, 0.010 at 1..4 hops on either side; at a chain's end 0.36, 0.30, 0.16,
//     0.062, 0.016.
//  3. Likelihood. s_i = bowScore(current, i), summed over the words C3 says the two share (a location
//     sharing none scores 0: as RTAB-Map scores through its dictionary's inverted index); mu and sigma their
//     mean and (population) standard deviation over H; L_i = (s_i - sigma) / mu when s_i > mu + sigma, else
//     1; L_v = mu / sigma + 1: a frame whose scores all look alike is a new place, one that stands out from
//     the spread is a revisit. With no spread (sigma = 0: one candidate, or all scored alike) the frame tells
//     nothing: L = 1 (prediction only) and no hypothesis.
//  4. Posterior P ∝ L Q over H and v, normalised.
//  5. Decision: the most probable location is the hypothesis when its own posterior exceeds
//     loop_threshold. RTAB-Map's code compares 1 - P(v) instead, the mass of every location together; but
//     T gives the locations 1 - rho = 0.1 of v's mass at every step, so on new places that sum stays near
//     0.1, about the 0.11 threshold, and whether it crosses depends on how the scores of unrelated places
//     happen to spread (on the tests' synthetic first passes it reaches 0.20). The peak's own mass separates
//     better there: at most 0.06 on a first pass, above 0.11 within four frames of a revisit.
//
// Scores are DBoW2's L1 score (bowScore) rather than the cosine of the tf-idf vectors: L1 is the better norm
// for retrieving bags of words (Nistér and Stewénius, CVPR 2006), the cosine's squares let a few heavy
// words decide, and every other C6 component of the project scores with it, so a score means one thing.
// RTAB-Map sums the tf-idf weights of the shared words instead; the normalisation in 3 is invariant to a
// scale of the scores, so what it needs from a score is only that it rank and spread places well.
//
// After an accepted loop the posterior is kept, as RTAB-Map keeps it (its filter resets only with the map):
// the mass at the loop location flows along the revisited path and keeps the next frames' hypotheses there.
// reset_after_loop restarts from P = {v: 1} instead. The trigger is read from working memory, not signalled:
// a kLoopConstraint link touching the previous call's current location that was not there at that call.
#pragma once

#include <cstddef>
#include <map>

#include "components/memory/memory_location.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class BayesLoopDetector : public CComponent<MemoryLoopDetectionInput, C6SampleSample> {
 public:
  struct Options {
    double loop_threshold = 0.11;
    int recent_excluded = 10;
    double virtual_place_prior = 0.9;
    double new_place_probability = 0.1;
    int neighbourhood = 4;
    double neighbour_sigma = 1.6;
    bool reset_after_loop = false;
  };

  // What the last call found, for reports; filled even when no hypothesis was output.
  struct Iteration {
    SampleId highest;                // the most probable candidate; invalid without candidates
    double highest_probability = 0;  // its posterior
    double virtual_probability = 1;  // 1 - this is the loop probability compared with loop_threshold
    std::size_t candidates = 0;
    double score_mean = 0;
    double score_std = 0;
  };

  explicit BayesLoopDetector(const Options& options);  // throws ConfigError for values out of range
  explicit BayesLoopDetector(Parameters& parameters);  // throws ConfigError naming the key

  // Throws std::invalid_argument without a memory or when the current location is not in it.
  CorrespondenceSet<C6SampleSample> match(const MemoryLoopDetectionInput& input) override;

  const Iteration& lastIteration() const { return iteration_; }
  // lastIteration() for reports: "highest" (the id; absent without candidates), "probability",
  // "virtual_probability", "candidates", "score_mean", "score_std".
  std::vector<std::pair<std::string, double>> lastFigures() const override;
  // The posterior over the last call's candidates; with lastIteration().virtual_probability it sums to 1.
  const std::map<SampleId, double>& posterior() const { return posterior_; }
  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  // Step 2 of the model: `previous` is the posterior restricted to the candidates (its keys).
  std::map<SampleId, double> predict(const WorkingMemory& memory, const std::map<SampleId, double>& previous,
                                     double& virtual_prediction) const;
  bool loopAcceptedSincePreviousCall(const WorkingMemory& memory) const;

  Options options_;
  std::map<SampleId, double> posterior_;
  double virtual_ = 1;
  Iteration iteration_;
  SampleId previous_current_;
  std::size_t previous_current_loops_ = 0;  // its kLoopConstraint links when it was the current location
};

}  // namespace modslam
