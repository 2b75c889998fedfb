#include "components/storage/sqlite_support.hpp"

namespace modslam::sqlite {

// SQLite keys are signed 64-bit; sample ids are allocated from 0 and never come near the top bit.
bool storable(SampleId id) {
  return id.valid() && id.value <= std::uint64_t(std::numeric_limits<std::int64_t>::max());
}

std::int64_t key(SampleId id) {
  if (!storable(id))
    throw std::invalid_argument("sample id " + std::to_string(id.value) + " cannot be stored");
  return static_cast<std::int64_t>(id.value);
}

SampleId sampleId(std::int64_t key) {
  return SampleId(static_cast<std::uint64_t>(key));
}

std::uint32_t storedWord(WordId word) {
  if (!word.valid()) return kNoWord;
  if (word.value >= kNoWord)
    throw std::invalid_argument("word id " + std::to_string(word.value) + " does not fit in 32 bits");
  return static_cast<std::uint32_t>(word.value);
}

WordId wordFrom(std::uint32_t stored) {
  return stored == kNoWord ? WordId() : WordId(stored);
}

std::vector<std::uint8_t> keypointsBlob(const std::vector<Keypoint>& keypoints) {
  BlobWriter blob(keypoints.size() * kKeypointBytes);
  for (const Keypoint& k : keypoints) {
    blob.put(k.raw.x());
    blob.put(k.raw.y());
    blob.put(k.undistorted.x());
    blob.put(k.undistorted.y());
    blob.put(k.angle_deg);
    blob.put(k.response);
    blob.put(static_cast<std::int32_t>(k.octave));
  }
  return std::move(blob.bytes());
}

std::vector<Keypoint> keypointsFrom(BlobReader blob, std::size_t count) {
  blob.expectSize(count * kKeypointBytes);
  std::vector<Keypoint> keypoints(count);
  for (Keypoint& k : keypoints) {
    k.raw.x() = blob.get<float>();
    k.raw.y() = blob.get<float>();
    k.undistorted.x() = blob.get<float>();
    k.undistorted.y() = blob.get<float>();
    k.angle_deg = blob.get<float>();
    k.response = blob.get<float>();
    k.octave = blob.get<std::int32_t>();
  }
  return keypoints;
}

// Row after row, so that a descriptor matrix that is a view into a larger one is stored as its own rows.
std::vector<std::uint8_t> descriptorsBlob(const cv::Mat& descriptors) {
  const std::size_t row_bytes = static_cast<std::size_t>(descriptors.cols);
  BlobWriter blob(descriptors.rows * row_bytes);
  for (int r = 0; r < descriptors.rows; ++r)
    blob.putBytes(descriptors.ptr<std::uint8_t>(r), row_bytes);
  return std::move(blob.bytes());
}

cv::Mat descriptorsFrom(BlobReader blob, int rows, int cols) {
  blob.expectSize(std::size_t(rows) * std::size_t(cols));
  cv::Mat descriptors(rows, cols, CV_8UC1);
  for (int r = 0; r < rows; ++r)
    std::memcpy(descriptors.ptr<std::uint8_t>(r), blob.take(cols), cols);
  return descriptors;
}

std::vector<std::uint8_t> floatsBlob(const std::vector<float>& values) {
  BlobWriter blob(values.size() * sizeof(float));
  blob.putBytes(values.data(), values.size() * sizeof(float));
  return std::move(blob.bytes());
}

std::vector<float> floatsFrom(BlobReader blob) {
  std::vector<float> values(blob.count(sizeof(float)));
  for (float& v : values)
    v = blob.get<float>();
  return values;
}

std::vector<std::uint8_t> wordsBlob(const std::vector<WordId>& words) {
  BlobWriter blob(words.size() * sizeof(std::uint32_t));
  for (const WordId word : words)
    blob.put(storedWord(word));
  return std::move(blob.bytes());
}

std::vector<WordId> wordsFrom(BlobReader blob) {
  std::vector<WordId> words(blob.count(sizeof(std::uint32_t)));
  for (WordId& word : words)
    word = wordFrom(blob.get<std::uint32_t>());
  return words;
}

std::vector<std::uint8_t> bowBlob(const BowVector& bow) {
  BlobWriter blob(bow.size() * kBowEntryBytes);
  for (const auto& [word, weight] : bow) {
    blob.put(storedWord(word));
    blob.put(weight);
  }
  return std::move(blob.bytes());
}

BowVector bowFrom(BlobReader blob) {
  BowVector bow(blob.count(kBowEntryBytes));
  for (auto& [word, weight] : bow) {
    word = wordFrom(blob.get<std::uint32_t>());
    weight = blob.get<float>();
  }
  return bow;
}

// Row-major, whatever Eigen's storage order.
std::vector<std::uint8_t> covarianceBlob(const Matrix6d& covariance) {
  BlobWriter blob(kCovarianceBytes);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      blob.put(covariance(r, c));
  return std::move(blob.bytes());
}

Matrix6d covarianceFrom(BlobReader blob) {
  blob.expectSize(kCovarianceBytes);
  Matrix6d covariance;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      covariance(r, c) = blob.get<double>();
  return covariance;
}

namespace {
constexpr std::string_view kHammingName = "hamming";

}  // namespace

std::string metricName(DescriptorMetric metric) {
  if (metric == DescriptorMetric::kHamming) return std::string(kHammingName);
  throw std::invalid_argument("descriptor metric " + std::to_string(static_cast<int>(metric)) +
                              " has no stored name");
}

DescriptorMetric metricNamed(const std::string& name) {
  if (name == kHammingName) return DescriptorMetric::kHamming;
  throw std::runtime_error("descriptors of unknown metric '" + name + "'");
}

std::string databaseName(sqlite3* db) {
  const char* path = sqlite3_db_filename(db, "main");
  return path && *path ? path : kInMemory;
}

[[noreturn]] void fail(sqlite3* db, std::string_view statement) {
  throw std::runtime_error("SQLite (" + databaseName(db) + "): " + std::string(statement) + ": " +
                           sqlite3_errmsg(db));
}

void execute(sqlite3* db, const char* sql) {
  if (sqlite3_exec(db, sql, nullptr, nullptr, nullptr) != SQLITE_OK) fail(db, sql);
}

std::optional<std::string> metaValue(sqlite3* db, const std::string& key) {
  Statement statement(db, "SELECT value FROM meta WHERE key = ?1");
  Query query(statement);
  query.bindText(1, key);
  if (!query.step()) return std::nullopt;
  return query.text(0);
}

}  // namespace modslam::sqlite
