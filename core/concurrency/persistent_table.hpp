// An immutable id -> value table with structural sharing, for map versions: values are shared_ptr<const V>
// held in fixed-size chunks indexed by the id's dense number. Changing one entry copies one chunk (256
// pointers) and the chunk index, never the values; every untouched chunk is shared with the previous version.
// Ids are expected to be allocated densely (0, 1, 2, ...), as the map store does.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <memory>
#include <vector>

namespace modslam {

template <class IdType, class Value>
class PersistentTable {
 public:
  using ValuePtr = std::shared_ptr<const Value>;
  static constexpr std::size_t kChunkSize = 256;

 private:
  using Chunk = std::array<ValuePtr, kChunkSize>;
  using ChunkIndex = std::vector<std::shared_ptr<const Chunk>>;

 public:
  PersistentTable() : chunks_(std::make_shared<const ChunkIndex>()) {}

  ValuePtr get(IdType id) const {
    const std::size_t chunk = id.value / kChunkSize;
    if (!id.valid() || chunk >= chunks_->size() || !(*chunks_)[chunk]) return nullptr;
    return (*(*chunks_)[chunk])[id.value % kChunkSize];
  }
  // The value without touching its reference count, for hot loops; valid while this table is alive.
  const Value* find(IdType id) const {
    const std::size_t chunk = id.value / kChunkSize;
    if (!id.valid() || chunk >= chunks_->size() || !(*chunks_)[chunk]) return nullptr;
    return (*(*chunks_)[chunk])[id.value % kChunkSize].get();
  }
  bool contains(IdType id) const { return find(id) != nullptr; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }

  // Calls f(const ValuePtr&) for every present value in id order.
  template <class F>
  void forEach(F&& f) const {
    for (const auto& chunk : *chunks_)
      if (chunk)
        for (const auto& value : *chunk)
          if (value) f(value);
  }

  // Calls f(IdType id, const Value* in_older, const Value* in_this) in id order for every id whose value
  // object differs between `older` and this table (added: in_older is null; erased: in_this is null). Chunks
  // the two tables share are skipped whole, so two versions of one lineage cost what differs between them;
  // unrelated tables cost their size. The pointers are valid while both tables are alive.
  template <class F>
  void forEachDifference(const PersistentTable& older, F&& f) const {
    if (chunks_ == older.chunks_) return;
    const ChunkIndex& before = *older.chunks_;
    const ChunkIndex& after = *chunks_;
    for (std::size_t c = 0; c < std::max(before.size(), after.size()); ++c) {
      const Chunk* old_chunk = c < before.size() ? before[c].get() : nullptr;
      const Chunk* new_chunk = c < after.size() ? after[c].get() : nullptr;
      if (old_chunk == new_chunk) continue;
      for (std::size_t i = 0; i < kChunkSize; ++i) {
        const Value* old_value = old_chunk ? (*old_chunk)[i].get() : nullptr;
        const Value* new_value = new_chunk ? (*new_chunk)[i].get() : nullptr;
        if (old_value != new_value) f(IdType(c * kChunkSize + i), old_value, new_value);
      }
    }
  }

  // True when `other` shares the chunk holding `id` with this table (no copy happened there).
  bool sharesChunkWith(const PersistentTable& other, IdType id) const {
    const std::size_t c = id.value / kChunkSize;
    return c < chunks_->size() && c < other.chunks_->size() && (*chunks_)[c] == (*other.chunks_)[c];
  }

  // Batch of edits against a base table; each touched chunk is copied once per batch, then `commit` yields
  // the new immutable table. The base is never modified.
  class Editor {
   public:
    explicit Editor(const PersistentTable& base)
        : chunks_(*base.chunks_), owned_(base.chunks_->size(), false), size_(base.size_) {}

    void set(IdType id, ValuePtr value) {
      auto& slot = mutableSlot(id);
      if (!slot && value) ++size_;
      if (slot && !value) --size_;
      slot = std::move(value);
    }
    void erase(IdType id) {
      if (get(id)) set(id, nullptr);
    }
    ValuePtr get(IdType id) const {
      const std::size_t c = id.value / kChunkSize;
      if (!id.valid() || c >= chunks_.size() || !chunks_[c]) return nullptr;
      return (*chunks_[c])[id.value % kChunkSize];
    }
    // As PersistentTable::find: no reference count; valid until the entry is set or erased.
    const Value* find(IdType id) const {
      const std::size_t c = id.value / kChunkSize;
      if (!id.valid() || c >= chunks_.size() || !chunks_[c]) return nullptr;
      return (*chunks_[c])[id.value % kChunkSize].get();
    }

    PersistentTable commit() && {
      PersistentTable table;
      table.chunks_ = std::make_shared<const ChunkIndex>(std::move(chunks_));
      table.size_ = size_;
      return table;
    }

   private:
    ValuePtr& mutableSlot(IdType id) {
      const std::size_t c = id.value / kChunkSize;
      if (c >= chunks_.size()) {
        chunks_.resize(c + 1);
        owned_.resize(c + 1, false);
      }
      if (!owned_[c]) {
        chunks_[c] = chunks_[c] ? std::make_shared<Chunk>(*chunks_[c]) : std::make_shared<Chunk>();
        owned_[c] = true;
      }
      // The chunk was created by this editor, so casting away const touches nothing shared.
      return const_cast<Chunk&>(*chunks_[c])[id.value % kChunkSize];
    }

    ChunkIndex chunks_;
    std::vector<bool> owned_;
    std::size_t size_;
  };

 private:
  std::shared_ptr<const ChunkIndex> chunks_;
  std::size_t size_ = 0;
};

}  // namespace modslam
