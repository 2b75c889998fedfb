#include "components/place_recognition/keyframe_index_store.hpp"

#include <algorithm>

#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {
using Postings = std::vector<SampleId>;

void removeWord(PersistentTable<WordId, Postings>::Editor& postings, WordId word, SampleId keyframe) {
  const Postings* list = postings.find(word);
  if (!list) return;
  auto edited = std::make_shared<Postings>(*list);
  edited->erase(std::remove(edited->begin(), edited->end(), keyframe), edited->end());
  if (edited->empty())
    postings.erase(word);
  else
    postings.set(word, std::move(edited));
}

void addWord(PersistentTable<WordId, Postings>::Editor& postings, WordId word, SampleId keyframe) {
  if (!word.valid()) return;
  auto edited = std::make_shared<Postings>();
  if (const Postings* list = postings.find(word)) *edited = *list;
  edited->insert(std::upper_bound(edited->begin(), edited->end(), keyframe), keyframe);
  postings.set(word, std::move(edited));
}

void removeFrom(PersistentTable<WordId, Postings>::Editor& postings, const BowVector& bow,
                SampleId keyframe) {
  for (const auto& [word, weight] : bow)
    removeWord(postings, word, keyframe);
}

// A keyframe's bag replaced by another: only the words that left or joined it change posting lists (new
// weights for the same words, as after an idf change, edit none).
void replaceIn(PersistentTable<WordId, Postings>::Editor& postings, const BowVector& before,
               const BowVector& after, SampleId keyframe) {
  auto b = before.begin();
  auto a = after.begin();
  while (b != before.end() || a != after.end()) {
    if (a == after.end() || (b != before.end() && b->first < a->first)) {
      removeWord(postings, (b++)->first, keyframe);
    } else if (b == before.end() || a->first < b->first) {
      addWord(postings, (a++)->first, keyframe);
    } else {
      ++a;
      ++b;
    }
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
    if (const BowVector* previous = documents.find(keyframe)) {
      replaceIn(postings, *previous, bow, keyframe);
    } else {
      for (const auto& [word, weight] : bow)
        addWord(postings, word, keyframe);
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
