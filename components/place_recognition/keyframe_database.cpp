#include "components/place_recognition/keyframe_database.hpp"

#include <algorithm>
#include <stdexcept>

namespace modslam {

namespace {
using Postings = std::vector<SampleId>;

void removeFrom(PersistentTable<WordId, Postings>::Editor& postings, const BowVector& bow,
                SampleId keyframe) {
  for (const auto& [word, weight] : bow) {
    const Postings* list = postings.find(word);
    if (!list) continue;
    auto edited = std::make_shared<Postings>(*list);
    edited->erase(std::remove(edited->begin(), edited->end(), keyframe), edited->end());
    if (edited->empty())
      postings.erase(word);
    else
      postings.set(word, std::move(edited));
  }
}
}  // namespace

KeyframeDatabase::KeyframeDatabase(Parameters&) {}

void KeyframeDatabase::add(SampleId keyframe, const BowVector& bow) {
  const auto base = versions_.latest();
  KeyframeIndex next = base->value;
  PersistentTable<WordId, Postings>::Editor postings(next.postings);
  if (const BowVector* previous = next.documents.find(keyframe)) removeFrom(postings, *previous, keyframe);
  for (const auto& [word, weight] : bow) {
    if (!word.valid()) continue;
    auto edited = std::make_shared<Postings>();
    if (const Postings* list = postings.find(word)) *edited = *list;
    edited->insert(std::upper_bound(edited->begin(), edited->end(), keyframe), keyframe);
    postings.set(word, std::move(edited));
  }
  next.postings = std::move(postings).commit();
  PersistentTable<SampleId, BowVector>::Editor documents(next.documents);
  documents.set(keyframe, std::make_shared<const BowVector>(bow));
  next.documents = std::move(documents).commit();
  versions_.publish(std::move(next));
}

void KeyframeDatabase::erase(SampleId keyframe) {
  const auto base = versions_.latest();
  const BowVector* bow = base->value.documents.find(keyframe);
  if (!bow) return;
  KeyframeIndex next = base->value;
  PersistentTable<WordId, Postings>::Editor postings(next.postings);
  removeFrom(postings, *bow, keyframe);
  next.postings = std::move(postings).commit();
  PersistentTable<SampleId, BowVector>::Editor documents(next.documents);
  documents.erase(keyframe);
  next.documents = std::move(documents).commit();
  versions_.publish(std::move(next));
}

CorrespondenceSet<C3FeatureSample> KeyframeDatabase::match(const KeyframeQuery& query) {
  if (!query.index || !query.bow)
    throw std::invalid_argument("keyframe database query without index or words");
  CorrespondenceSet<C3FeatureSample> out;
  for (const auto& [word, weight] : *query.bow)
    if (const Postings* list = query.index->postings.find(word))
      for (const SampleId keyframe : *list)
        out.items.push_back({word, keyframe});
  return out;
}

void KeyframeDatabase::registerWith(ComponentRegistry& registry) {
  registry.add<KeyframeDatabase, KeyframeDatabase>(
      "inverted_index_keyframe_database",
      "C3: inverted index visual word -> keyframes, published as immutable versions");
}

}  // namespace modslam
