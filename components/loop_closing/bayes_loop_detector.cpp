#include "components/loop_closing/bayes_loop_detector.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <optional>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

#include "components/place_recognition/visual_vocabulary.hpp"

namespace modslam {
namespace {

// Scores are sums of float weights: two candidates scoring alike can differ by rounding, which is no spread.
constexpr double kNoSpread = 1e-9;

using Adjacency = std::unordered_map<SampleId, std::vector<SampleId>>;

Adjacency adjacencyOf(const WorkingMemory& memory) {
  Adjacency adjacency;
  for (const MemoryLink& link : memory.links) {
    adjacency[link.from].push_back(link.to);
    adjacency[link.to].push_back(link.from);
  }
  return adjacency;
}

// Every location within `depth` hops of `start`, with its hop count (start itself at 0).
std::vector<std::pair<SampleId, int>> within(const Adjacency& adjacency, SampleId start, int depth) {
  std::vector<std::pair<SampleId, int>> reached{{start, 0}};
  std::unordered_map<SampleId, int> hops{{start, 0}};
  std::deque<SampleId> queue{start};
  while (!queue.empty()) {
    const SampleId at = queue.front();
    queue.pop_front();
    const int next = hops[at] + 1;
    const auto it = adjacency.find(at);
    if (next > depth || it == adjacency.end()) continue;
    for (const SampleId neighbour : it->second)
      if (hops.emplace(neighbour, next).second) {
        reached.emplace_back(neighbour, next);
        queue.push_back(neighbour);
      }
  }
  return reached;
}

std::size_t loopLinksTouching(const WorkingMemory& memory, SampleId id) {
  std::size_t count = 0;
  for (const MemoryLink& link : memory.links)
    if (link.kind == MemoryLink::Kind::kLoopConstraint && (link.from == id || link.to == id)) ++count;
  return count;
}

BayesLoopDetector::Options checked(const BayesLoopDetector::Options& o) {
  const auto open_unit = [](double v) { return v > 0 && v < 1; };
  if (!open_unit(o.loop_threshold))
    throw ConfigError("bayes_loop_detector: loop_threshold must be in (0, 1)");
  if (o.recent_excluded < 0) throw ConfigError("bayes_loop_detector: recent_excluded must be non-negative");
  // Both strictly inside (0, 1) keep the virtual place's mass positive, so the posterior never runs empty.
  if (!open_unit(o.virtual_place_prior))
    throw ConfigError("bayes_loop_detector: virtual_place_prior must be in (0, 1)");
  if (!open_unit(o.new_place_probability))
    throw ConfigError("bayes_loop_detector: new_place_probability must be in (0, 1)");
  if (o.neighbourhood < 0) throw ConfigError("bayes_loop_detector: neighbourhood must be non-negative");
  if (!(o.neighbour_sigma > 0)) throw ConfigError("bayes_loop_detector: neighbour_sigma must be positive");
  return o;
}

}  // namespace

BayesLoopDetector::BayesLoopDetector(const Options& options) : options_(checked(options)) {}

BayesLoopDetector::BayesLoopDetector(Parameters& p) {
  const Options d;
  const auto open_unit = [](const double& v) { return v > 0 && v < 1; };
  const auto non_negative = [](const int& v) { return v >= 0; };
  options_.loop_threshold = p.get<double>("loop_threshold", d.loop_threshold, open_unit, "in (0, 1)");
  options_.recent_excluded = p.get<int>("recent_excluded", d.recent_excluded, non_negative, "non-negative");
  options_.virtual_place_prior =
      p.get<double>("virtual_place_prior", d.virtual_place_prior, open_unit, "in (0, 1)");
  options_.new_place_probability =
      p.get<double>("new_place_probability", d.new_place_probability, open_unit, "in (0, 1)");
  options_.neighbourhood = p.get<int>("neighbourhood", d.neighbourhood, non_negative, "non-negative");
  options_.neighbour_sigma = p.get<double>(
      "neighbour_sigma", d.neighbour_sigma, [](const double& v) { return v > 0; }, "positive");
  options_.reset_after_loop = p.get<bool>("reset_after_loop", d.reset_after_loop);
}

bool BayesLoopDetector::loopAcceptedSincePreviousCall(const WorkingMemory& memory) const {
  return previous_current_.valid() && loopLinksTouching(memory, previous_current_) > previous_current_loops_;
}

std::map<SampleId, double> BayesLoopDetector::predict(const WorkingMemory& memory,
                                                      const std::map<SampleId, double>& previous,
                                                      double& virtual_prediction) const {
  const double rho = options_.virtual_place_prior;
  const double lambda = options_.new_place_probability;
  const double from_virtual = virtual_ * (1 - rho) / double(previous.size());
  std::map<SampleId, double> prediction;
  for (const auto& [id, mass] : previous)
    prediction.emplace_hint(prediction.end(), id, from_virtual);
  virtual_prediction = virtual_ * rho;

  std::vector<double> weight(options_.neighbourhood + 1);
  double chain_end = 0;
  for (int d = 0; d <= options_.neighbourhood; ++d) {
    weight[d] = std::exp(-double(d * d) / (2 * options_.neighbour_sigma * options_.neighbour_sigma));
    chain_end += weight[d];
  }
  const Adjacency adjacency = adjacencyOf(memory);
  std::vector<std::pair<std::map<SampleId, double>::iterator, double>> shares;
  for (const auto& [j, mass] : previous) {
    if (mass <= 0) continue;
    virtual_prediction += mass * lambda;
    shares.clear();
    double total = 0;
    for (const auto& [i, hops] : within(adjacency, j, options_.neighbourhood)) {
      const auto it = prediction.find(i);
      if (it == prediction.end()) continue;  // not a candidate: recent, or the current location
      const double share = (1 - lambda) * weight[hops] / chain_end;
      shares.emplace_back(it, share);
      total += share;
    }
    const double scale = total > 1 - lambda ? (1 - lambda) / total : 1.0;
    for (const auto& [it, share] : shares)
      it->second += mass * share * scale;
    if (total < 1 - lambda) prediction[j] += mass * (1 - lambda - total);
  }
  return prediction;
}

CorrespondenceSet<C6SampleSample> BayesLoopDetector::match(const MemoryLoopDetectionInput& input) {
  if (!input.memory) throw std::invalid_argument("bayes loop detection needs a working memory");
  const WorkingMemory& memory = *input.memory;
  const MemoryLocation* current = memory.location(input.current);
  if (!current) throw std::invalid_argument("bayes loop detection: current location not in working memory");
  if (!input.index || !input.lookup)
    throw std::invalid_argument("bayes loop detection needs the place index and its C3 lookup");

  if (options_.reset_after_loop && loopAcceptedSincePreviousCall(memory)) {
    posterior_.clear();
    virtual_ = 1;
  }
  previous_current_ = input.current;
  previous_current_loops_ = loopLinksTouching(memory, input.current);

  // Candidates: ascending ids without the current one, then the recent window off the end.
  std::vector<SampleId> candidates;
  candidates.reserve(memory.locations.size());
  for (const auto& [id, location] : memory.locations)
    if (id != input.current) candidates.push_back(id);
  candidates.resize(candidates.size() - std::min<std::size_t>(candidates.size(), options_.recent_excluded));

  iteration_ = Iteration{};
  iteration_.candidates = candidates.size();
  CorrespondenceSet<C6SampleSample> hypotheses;
  if (candidates.empty()) {
    posterior_.clear();
    virtual_ = 1;
    return hypotheses;
  }

  std::map<SampleId, double> previous;
  for (const SampleId id : candidates) {
    const auto it = posterior_.find(id);
    previous.emplace_hint(previous.end(), id, it == posterior_.end() ? 0.0 : it->second);
  }
  double virtual_prediction = 0;
  std::map<SampleId, double> prediction = predict(memory, previous, virtual_prediction);

  // C3: the locations sharing a word with the current one. Their L1 score sums over the shared words only
  // (bowScore's sum, in the same word order, so the same number); a location sharing none scores 0.
  const BowVector& query = current->sample.bow;
  const CorrespondenceSet<C3FeatureSample> shared = input.lookup->match({input.index, &query});
  std::map<SampleId, double> common;
  auto query_word = query.begin();
  for (const C3FeatureSample& entry : shared.items) {
    while (query_word->first != entry.word)
      ++query_word;  // entries are grouped by word in the query's order
    const BowVector* bag = input.index->documents.find(entry.sample);
    if (!bag) continue;
    const auto in_bag = std::lower_bound(bag->begin(), bag->end(), entry.word,
                                         [](const auto& a, const WordId& w) { return a.first < w; });
    if (in_bag == bag->end() || in_bag->first != entry.word) continue;
    const double va = query_word->second, vb = in_bag->second;
    common[entry.sample] += std::abs(va) + std::abs(vb) - std::abs(va - vb);
  }
  std::vector<double> scores;
  scores.reserve(candidates.size());
  double mean = 0;
  for (const SampleId id : candidates) {
    const auto it = common.find(id);
    scores.push_back(it == common.end() ? 0.0 : 0.5 * it->second);
    mean += scores.back();
  }
  mean /= double(scores.size());
  double variance = 0;
  for (const double s : scores)
    variance += (s - mean) * (s - mean);
  const double std_dev = std::sqrt(variance / double(scores.size()));
  iteration_.score_mean = mean;
  iteration_.score_std = std_dev;
  const bool informative = std_dev > kNoSpread;

  if (informative) {
    std::size_t k = 0;
    for (auto& [id, p] : prediction) {
      const double s = scores[k++];
      if (s > mean + std_dev) p *= (s - std_dev) / mean;
    }
    virtual_prediction *= mean / std_dev + 1;
  }
  double total = virtual_prediction;
  for (const auto& [id, p] : prediction)
    total += p;
  posterior_ = std::move(prediction);
  virtual_ = virtual_prediction / total;
  for (auto& [id, p] : posterior_) {
    p /= total;
    if (p > iteration_.highest_probability) iteration_.highest = id, iteration_.highest_probability = p;
  }
  iteration_.virtual_probability = virtual_;

  if (informative && iteration_.highest_probability > options_.loop_threshold)
    hypotheses.items.push_back({input.current, iteration_.highest, C6SampleSample::Kind::kLoopHypothesis,
                                iteration_.highest_probability, std::nullopt, std::nullopt});
  return hypotheses;
}

std::vector<std::pair<std::string, double>> BayesLoopDetector::lastFigures() const {
  std::vector<std::pair<std::string, double>> figures = {
      {"probability", iteration_.highest_probability},
      {"virtual_probability", iteration_.virtual_probability},
      {"candidates", double(iteration_.candidates)}};
  if (iteration_.highest.valid()) figures.push_back({"highest", double(iteration_.highest.value)});
  return figures;
}

void BayesLoopDetector::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<MemoryLoopDetectionInput, C6SampleSample>, BayesLoopDetector>(
      "bayes_loop_detector",
      "C6: RTAB-Map's discrete Bayes filter over working memory (virtual place, graph-neighbour prediction); "
      "the most probable location as the loop hypothesis");
}

}  // namespace modslam
