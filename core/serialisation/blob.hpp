// Bytes in a fixed layout, for what modslam stores outside the process (SQLite blobs of the long-term
// memory and the map file, a vocabulary's saved contents): BlobWriter appends values, BlobReader reads them
// back and refuses, naming what it reads, a blob that is shorter or longer than its layout.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace modslam {

// Blobs are the host's bytes, documented as little-endian: every platform modslam builds for is. A big-endian
// port would have to swap in BlobWriter::put and BlobReader::get, and this stops it from silently writing
// files no other machine reads.
static_assert(std::endian::native == std::endian::little, "modslam's stored blobs are little-endian");

class BlobWriter {
 public:
  explicit BlobWriter(std::size_t capacity = 0) { bytes_.reserve(capacity); }
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    putBytes(&value, sizeof(T));
  }
  // A length-prefixed vector of trivially copyable values (BlobReader::getVector reads it).
  template <class T>
  void putVector(const std::vector<T>& values) {
    put(static_cast<std::uint64_t>(values.size()));
    putBytes(values.data(), values.size() * sizeof(T));
  }
  void putString(const std::string& text) {
    put(static_cast<std::uint64_t>(text.size()));
    putBytes(text.data(), text.size());
  }
  void putBytes(const void* data, std::size_t size) {
    const auto* begin = static_cast<const std::uint8_t*>(data);
    bytes_.insert(bytes_.end(), begin, begin + size);
  }
  std::vector<std::uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

// Reads a blob of a known layout; a blob of another length than its layout gives is corrupt and refused,
// naming the column (`what`), rather than read past its end or half used.
class BlobReader {
 public:
  BlobReader(const void* data, std::size_t size, std::string what)
      : data_(static_cast<const std::uint8_t*>(data)), size_(size), what_(std::move(what)) {}

  std::size_t size() const { return size_; }
  // How many elements of `element_bytes` the blob holds; throws unless it holds a whole number of them.
  std::size_t count(std::size_t element_bytes) const {
    if (size_ % element_bytes != 0)
      corrupt("is not a whole number of " + std::to_string(element_bytes) + "-byte entries");
    return size_ / element_bytes;
  }
  void expectSize(std::size_t expected) const {
    if (size_ != expected) corrupt("should hold " + std::to_string(expected) + " bytes");
  }
  // For layouts of variable length: throws unless every byte has been read.
  void expectEnd() const {
    if (offset_ != size_) corrupt("has " + std::to_string(size_ - offset_) + " bytes after its end");
  }
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, take(sizeof(T)), sizeof(T));
    return value;
  }
  template <class T>
  std::vector<T> getVector() {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto count = get<std::uint64_t>();
    if (count > (size_ - offset_) / sizeof(T)) corrupt("ends early");
    std::vector<T> values(count);
    if (count > 0) std::memcpy(values.data(), take(count * sizeof(T)), count * sizeof(T));
    return values;
  }
  std::string getString() {
    const auto count = get<std::uint64_t>();
    if (count > size_ - offset_) corrupt("ends early");
    const auto* chars = reinterpret_cast<const char*>(take(count));
    return std::string(chars, count);
  }
  const std::uint8_t* take(std::size_t bytes) {
    if (offset_ + bytes > size_) corrupt("ends early");
    const std::uint8_t* at = data_ + offset_;
    offset_ += bytes;
    return at;
  }

 private:
  [[noreturn]] void corrupt(const std::string& why) const {
    throw std::runtime_error(what_ + " (" + std::to_string(size_) + " bytes) " + why);
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
  std::string what_;
};

}  // namespace modslam
