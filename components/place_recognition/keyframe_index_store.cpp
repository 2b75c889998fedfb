#include "components/place_recognition/keyframe_index_store.hpp"

#include <algorithm>

#include "core/composition/component_registry.hpp"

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

KeyframeIndexStore::KeyframeIndexStore(Parameters&) {}

void KeyframeIndexStore::apply(const KeyframeIndexChange& change) {
  const auto base = versions_.latest();
  KeyframeIndex next = base->value;
  PersistentTable<WordId, Postings>::Editor postings(next.postings);
  PersistentTable<SampleId, BowVector>::Editor documents(next.documents);
  for (const SampleId keyframe : change.erased) {
    const BowVector* bow = documents.find(keyframe);
    if (!bow) continue;
    removeFrom(postings, *bow, keyframe);
    documents.erase(keyframe);
  }
  for (const auto& [keyframe, bow] : change.added) {
    if (const BowVector* previous = documents.find(keyframe)) removeFrom(postings, *previous, keyframe);
    for (const auto& [word, weight] : bow) {
      if (!word.valid()) continue;
      auto edited = std::make_shared<Postings>();
      if (const Postings* list = postings.find(word)) *edited = *list;
      edited->insert(std::upper_bound(edited->begin(), edited->end(), keyframe), keyframe);
      postings.set(word, std::move(edited));
    }
    documents.set(keyframe, std::make_shared<const BowVector>(bow));
  }
  next.postings = std::move(postings).commit();
  next.documents = std::move(documents).commit();
  versions_.publish(std::move(next));
}

void KeyframeIndexStore::registerWith(ComponentRegistry& registry) {
  registry.add<KeyframeIndexStorage, KeyframeIndexStore>(
      "inverted_index_keyframe_store",
      "DS: place-recognition database, inverted index visual word -> keyframes with their bags of words, "
      "published as immutable versions");
}

}  // namespace modslam
