// SQLite and blob helpers shared by the files modslam writes: the long-term memory
// (components/memory/sqlite_long_term_memory.*) and the map file (services/maps/map_file.*). A feature set is
// stored the same way in both (the blob layouts of docs/long_term_memory.md), so a location moved between
// them keeps every byte. RAII over the C API: a prepared statement, one use of it (reset when the use ends),
// a transaction rolled back unless committed; every failing call throws std::runtime_error naming the file.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <sqlite3.h>

#include "core/entities/feature.hpp"
#include "core/entities/sample.hpp"
#include "core/geometry/se3.hpp"
#include "core/serialisation/blob.hpp"

namespace modslam::sqlite {

inline constexpr const char* kInMemory = ":memory:";
// A word id is stored in 32 bits; the invalid id (a feature without a word) as the largest value.
inline constexpr std::uint32_t kNoWord = std::numeric_limits<std::uint32_t>::max();
inline constexpr std::size_t kKeypointBytes = 6 * sizeof(float) + sizeof(std::int32_t);
inline constexpr std::size_t kBowEntryBytes = sizeof(std::uint32_t) + sizeof(float);
inline constexpr std::size_t kCovarianceBytes = 36 * sizeof(double);

// SQLite keys are signed 64-bit; ids are allocated from 0 and never come near the top bit.
bool storable(SampleId id);
std::int64_t key(SampleId id);  // throws std::invalid_argument for an id that cannot be stored
SampleId sampleId(std::int64_t key);
std::uint32_t storedWord(WordId word);  // throws std::invalid_argument beyond 32 bits
WordId wordFrom(std::uint32_t stored);
// A descriptor metric as stored ("hamming"); metricNamed throws std::runtime_error for an unknown name.
std::string metricName(DescriptorMetric metric);
DescriptorMetric metricNamed(const std::string& name);

std::vector<std::uint8_t> keypointsBlob(const std::vector<Keypoint>& keypoints);
std::vector<Keypoint> keypointsFrom(BlobReader blob, std::size_t count);
std::vector<std::uint8_t> descriptorsBlob(const cv::Mat& descriptors);
cv::Mat descriptorsFrom(BlobReader blob, int rows, int cols);
std::vector<std::uint8_t> floatsBlob(const std::vector<float>& values);
std::vector<float> floatsFrom(BlobReader blob);
std::vector<std::uint8_t> wordsBlob(const std::vector<WordId>& words);
std::vector<WordId> wordsFrom(BlobReader blob);
std::vector<std::uint8_t> bowBlob(const BowVector& bow);
BowVector bowFrom(BlobReader blob);
std::vector<std::uint8_t> covarianceBlob(const Matrix6d& covariance);
Matrix6d covarianceFrom(BlobReader blob);

// --- SQLite ------------------------------------------------------------------------------------------------

// The file a connection has open, or ":memory:".
std::string databaseName(sqlite3* db);
[[noreturn]] void fail(sqlite3* db, std::string_view statement);
void execute(sqlite3* db, const char* sql);

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &statement_, nullptr) != SQLITE_OK)
      fail(db, sql);
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  sqlite3* db() const { return db_; }
  sqlite3_stmt* get() const { return statement_; }

 private:
  sqlite3* db_;
  sqlite3_stmt* statement_ = nullptr;
};

// One use of a prepared statement. It is reset when the use ends, an exception included, so that no
// statement keeps reading across the ROLLBACK that follows.
class Query {
 public:
  explicit Query(const Statement& statement) : db_(statement.db()), statement_(statement.get()) {}
  ~Query() {
    sqlite3_reset(statement_);
    sqlite3_clear_bindings(statement_);
  }
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;

  // Values are copied when bound (SQLITE_TRANSIENT), so a temporary blob may be passed.
  Query& bindInteger(int index, std::int64_t value) {
    return check(sqlite3_bind_int64(statement_, index, value));
  }
  Query& bindReal(int index, double value) { return check(sqlite3_bind_double(statement_, index, value)); }
  Query& bindText(int index, const std::string& value) {
    return check(
        sqlite3_bind_text64(statement_, index, value.data(), value.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  // An empty blob is bound as a zero-length blob, not NULL (a null data pointer would bind NULL).
  Query& bindBlob(int index, const std::vector<std::uint8_t>& bytes) {
    if (bytes.empty()) return check(sqlite3_bind_zeroblob(statement_, index, 0));
    return check(sqlite3_bind_blob64(statement_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
  }
  Query& bindNull(int index) { return check(sqlite3_bind_null(statement_, index)); }
  // tx ty tz qx qy qz qw into seven parameters from `first_index`.
  Query& bindPose(int first_index, const SE3& pose) {
    const std::array<double, 7> tum = pose.toTum();
    for (int i = 0; i < 7; ++i)
      bindReal(first_index + i, tum[i]);
    return *this;
  }
  Query& bindNulls(int first_index, int count) {
    for (int i = 0; i < count; ++i)
      bindNull(first_index + i);
    return *this;
  }
  // Seven NULLs without a pose; a NULL without a covariance (row-major blob, covarianceBlob()).
  Query& bindOptionalPose(int first_index, const std::optional<SE3>& pose) {
    return pose ? bindPose(first_index, *pose) : bindNulls(first_index, 7);
  }
  Query& bindOptionalCovariance(int index, const std::optional<Matrix6d>& covariance) {
    return covariance ? bindBlob(index, covarianceBlob(*covariance)) : bindNull(index);
  }

  // True with a row to read, false when the statement is done.
  bool step() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(db_, sqlite3_sql(statement_));
  }
  // For statements that return no rows.
  void run() {
    if (step()) throw std::logic_error(std::string("statement returned rows: ") + sqlite3_sql(statement_));
  }

  bool isNull(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }
  std::int64_t integer(int column) const { return sqlite3_column_int64(statement_, column); }
  double real(int column) const { return sqlite3_column_double(statement_, column); }
  std::string text(int column) const {
    const auto* chars = reinterpret_cast<const char*>(sqlite3_column_text(statement_, column));
    return chars ? std::string(chars, sqlite3_column_bytes(statement_, column)) : std::string();
  }
  // Valid until the next step; `what` names the column in the refusal of a corrupt blob.
  BlobReader blob(int column, const std::string& what) const {
    const void* data = sqlite3_column_blob(statement_, column);
    const int size = sqlite3_column_bytes(statement_, column);
    return BlobReader(data, static_cast<std::size_t>(size), databaseName(db_) + ": " + what);
  }
  SE3 pose(int first_column) const {
    std::array<double, 7> tum;
    for (int i = 0; i < 7; ++i)
      tum[i] = real(first_column + i);
    return SE3::fromTum(tum);
  }

 private:
  Query& check(int rc) {
    if (rc != SQLITE_OK) fail(db_, sqlite3_sql(statement_));
    return *this;
  }

  sqlite3* db_;
  sqlite3_stmt* statement_;
};

// BEGIN ... COMMIT, rolled back when left without commit() (an exception on the way).
class Transaction {
 public:
  Transaction(sqlite3* db, const char* begin) : db_(db) { execute(db, begin); }
  ~Transaction() {
    // A failing ROLLBACK cannot be reported from a destructor; SQLite then rolls back when the connection
    // closes, or at the next open from the log.
    if (open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit() {
    execute(db_, "COMMIT");
    open_ = false;
  }

 private:
  sqlite3* db_;
  bool open_ = true;
};

std::optional<std::string> metaValue(sqlite3* db, const std::string& key);

}  // namespace modslam::sqlite
