#include "components/memory/sqlite_long_term_memory.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>
#include <stdexcept>
#include <string_view>
#include <type_traits>
#include <utility>

#include "components/storage/sqlite_support.hpp"

namespace modslam {
namespace {

using namespace sqlite;

// Another writer (someone editing the file with the sqlite3 CLI) holds the write lock for this long at most
// before a batch gives up; readers never block a WAL writer.
constexpr int kBusyTimeoutMs = 1000;

constexpr const char* kSchema = R"sql(
CREATE TABLE meta (
  key TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE locations (
  id INTEGER PRIMARY KEY,
  stamp REAL NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
  qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL, qw REAL NOT NULL,
  odom_tx REAL, odom_ty REAL, odom_tz REAL, odom_qx REAL, odom_qy REAL, odom_qz REAL, odom_qw REAL,
  weight REAL NOT NULL,
  bow BLOB NOT NULL
);
CREATE TABLE features (
  location_id INTEGER PRIMARY KEY REFERENCES locations(id) ON DELETE CASCADE,
  descriptor_name TEXT NOT NULL,
  descriptor_bits INTEGER NOT NULL,
  descriptor_metric TEXT NOT NULL,
  pyramid_levels INTEGER NOT NULL,
  pyramid_scale_factor REAL NOT NULL,
  disparity_sigma REAL NOT NULL,
  keypoint_count INTEGER NOT NULL,
  keypoints BLOB NOT NULL,
  descriptor_rows INTEGER NOT NULL,
  descriptor_bytes INTEGER NOT NULL,
  descriptors BLOB NOT NULL,
  depth BLOB NOT NULL,
  right_u BLOB NOT NULL,
  words BLOB NOT NULL
);
CREATE TABLE points (
  location_id INTEGER NOT NULL REFERENCES locations(id) ON DELETE CASCADE,
  feature INTEGER NOT NULL,
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
  PRIMARY KEY (location_id, feature)
) WITHOUT ROWID;
CREATE TABLE links (
  from_id INTEGER NOT NULL,
  to_id INTEGER NOT NULL,
  kind TEXT NOT NULL
    CHECK (kind IN ('odometry', 'covisibility', 'spanning_tree', 'loop_hypothesis', 'loop_constraint')),
  weight REAL NOT NULL,
  tx REAL, ty REAL, tz REAL, qx REAL, qy REAL, qz REAL, qw REAL,
  covariance BLOB,
  PRIMARY KEY (from_id, to_id, kind)
) WITHOUT ROWID;
CREATE INDEX links_by_to ON links(to_id);
)sql";

// A fresh run (keep_existing: false) keeps the schema and the file, and nothing stored in it.
constexpr const char* kEmptyTables = R"sql(
DELETE FROM links;
DELETE FROM points;
DELETE FROM features;
DELETE FROM locations;
DELETE FROM meta WHERE key <> 'schema_version';
)sql";

constexpr std::array<std::pair<MemoryLink::Kind, std::string_view>, 5> kLinkKinds{{
    {MemoryLink::Kind::kOdometry, "odometry"},
    {MemoryLink::Kind::kCovisibility, "covisibility"},
    {MemoryLink::Kind::kSpanningTree, "spanning_tree"},
    {MemoryLink::Kind::kLoopHypothesis, "loop_hypothesis"},
    {MemoryLink::Kind::kLoopConstraint, "loop_constraint"},
}};

std::string linkKindName(MemoryLink::Kind kind) {
  for (const auto& [k, name] : kLinkKinds)
    if (k == kind) return std::string(name);
  throw std::invalid_argument("link of an unknown kind " + std::to_string(static_cast<int>(kind)));
}

MemoryLink::Kind linkKindNamed(const std::string& name) {
  for (const auto& [kind, n] : kLinkKinds)
    if (n == name) return kind;
  throw std::runtime_error("long-term memory holds a link of unknown kind '" + name + "'");
}

// Creates the schema in an empty database, checks the one an existing file has, and empties it for a fresh
// run; in one transaction, so that an interrupted start leaves the file as it was.
void prepareSchema(sqlite3* db, const std::string& file, bool keep_existing) {
  Transaction transaction(db, "BEGIN IMMEDIATE");
  std::set<std::string> tables;
  {
    Statement statement(db, "SELECT name FROM sqlite_master WHERE type = 'table'");
    Query query(statement);
    while (query.step())
      tables.insert(query.text(0));
  }
  const std::string expected = std::to_string(SqliteLongTermMemory::kSchemaVersion);
  if (tables.empty()) {
    execute(db, kSchema);
    Statement statement(db, "INSERT INTO meta (key, value) VALUES ('schema_version', ?1)");
    Query(statement).bindText(1, expected).run();
  } else {
    if (!tables.count("meta"))
      throw std::runtime_error("sqlite_long_term_memory: " + file +
                               " is an SQLite database but not a long-term memory (it has no meta table); "
                               "name another file");
    const std::string version = metaValue(db, "schema_version").value_or("none");
    if (version != expected)
      throw std::runtime_error("sqlite_long_term_memory: " + file + " has long-term memory schema version " +
                               version + ", this build reads version " + expected +
                               "; move the file away or name another");
    if (!keep_existing) execute(db, kEmptyTables);
  }
  transaction.commit();
}

// An open connection, configured (WAL, synchronous, foreign keys) and with its schema ready, before any
// statement of the memory is prepared on it.
class Connection {
 public:
  Connection(const std::string& path, SqliteLongTermMemory::Synchronous synchronous, bool keep_existing) {
    // NOMUTEX: one thread at a time uses the connection (the memory thread); snapshot() never touches it.
    const int rc = sqlite3_open_v2(path.c_str(), &db_,
                                   SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
      const std::string message = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close_v2(db_);
      throw std::runtime_error("sqlite_long_term_memory: cannot open " + path + ": " + message);
    }
    try {
      configure(path, synchronous);
      prepareSchema(db_, path, keep_existing);
    } catch (...) {
      sqlite3_close_v2(db_);  // the destructor does not run for a constructor that throws
      throw;
    }
  }
  ~Connection() { sqlite3_close_v2(db_); }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* get() const { return db_; }

 private:
  void configure(const std::string& path, SqliteLongTermMemory::Synchronous synchronous) {
    sqlite3_busy_timeout(db_, kBusyTimeoutMs);
    {
      Statement statement(db_, "PRAGMA journal_mode = WAL");
      Query query(statement);
      const std::string mode = query.step() ? query.text(0) : std::string();
      // An in-memory database has no log to write ahead ("memory"); a file that cannot have one (a file
      // system without shared memory) is refused rather than run without the guarantees documented.
      if (mode != "wal" && path != kInMemory)
        throw std::runtime_error("sqlite_long_term_memory: " + path + ": journal_mode is '" + mode +
                                 "', the write-ahead log could not be enabled");
    }
    execute(db_, synchronous == SqliteLongTermMemory::Synchronous::kFull ? "PRAGMA synchronous = FULL"
                                                                         : "PRAGMA synchronous = NORMAL");
    execute(db_, "PRAGMA foreign_keys = ON");
  }

  sqlite3* db_ = nullptr;
};

std::optional<DescriptorKind> storedDescriptorKind(sqlite3* db) {
  const std::optional<std::string> name = metaValue(db, "descriptor_name");
  if (!name) return std::nullopt;
  DescriptorKind kind;
  kind.name = *name;
  kind.bits = std::stoi(metaValue(db, "descriptor_bits").value_or("0"));
  kind.metric = metricNamed(metaValue(db, "descriptor_metric").value_or(""));
  return kind;
}

// Every stored location with the ids linked to it, from the whole file (at open).
LongTermMemoryIndex readIndex(sqlite3* db) {
  LongTermMemoryIndex index;
  {
    Statement statement(db, "SELECT id FROM locations");
    Query query(statement);
    while (query.step())
      index.neighbours[sampleId(query.integer(0))];
  }
  Statement statement(db, "SELECT from_id, to_id FROM links");
  Query query(statement);
  while (query.step()) {
    const SampleId from = sampleId(query.integer(0)), to = sampleId(query.integer(1));
    if (auto it = index.neighbours.find(from); it != index.neighbours.end()) it->second.push_back(to);
    if (auto it = index.neighbours.find(to); it != index.neighbours.end()) it->second.push_back(from);
  }
  for (auto& [id, neighbours] : index.neighbours) {
    std::sort(neighbours.begin(), neighbours.end());
    neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
  }
  return index;
}

// The descriptor kind the batch's locations have, after checking everything about the batch that would
// otherwise fail half way through it (so that such a batch is refused before the database is touched).
std::optional<DescriptorKind> checkedBatchKind(const LongTermMemoryChange& change,
                                               std::optional<DescriptorKind> kind, const std::string& file) {
  for (const auto& location : change.transferred) {
    if (!location || !location->sample.features)
      throw std::invalid_argument("sqlite_long_term_memory: a transferred location has no features");
    const Sample& sample = location->sample;
    key(sample.id);
    const FeatureSet& features = *sample.features;
    const std::string which = "location " + std::to_string(sample.id.value);
    if (!kind) kind = features.descriptor_kind;
    if (features.descriptor_kind != *kind)
      throw std::invalid_argument("sqlite_long_term_memory: " + which + " has " +
                                  describe(features.descriptor_kind) + " descriptors, the locations of " +
                                  file + " have " + describe(*kind));
    if (!kind->binary())
      throw std::invalid_argument("sqlite_long_term_memory: " + which + " has " + describe(*kind) +
                                  " descriptors; only binary rows of bytes are stored");
    const cv::Mat& d = features.descriptors;
    if (!d.empty() && (d.type() != CV_8UC1 || d.cols != kind->bytes()))
      throw std::invalid_argument("sqlite_long_term_memory: " + which + "'s descriptors are not " +
                                  std::to_string(kind->bytes()) + "-byte CV_8UC1 rows");
    for (const WordId word : features.words)
      storedWord(word);
    for (const auto& entry : sample.bow)
      storedWord(entry.first);
  }
  for (const MemoryLink& link : change.links) {
    key(link.from);
    key(link.to);
    linkKindName(link.kind);
  }
  for (const SampleId id : change.retrieved)
    key(id);
  return kind;
}

}  // namespace

// The connection and the statements the memory runs on it, prepared once.
struct SqliteLongTermMemory::Database {
  Database(const std::string& path, const Options& options)
      : connection(path, options.synchronous, options.keep_existing) {}

  sqlite3* db() const { return connection.get(); }

  void insertLocation(const MemoryLocation& location) const {
    const Sample& sample = location.sample;
    const std::int64_t id = key(sample.id);
    {
      Query query(insert_location);
      query.bindInteger(1, id)
          .bindReal(2, sample.stamp)
          .bindPose(3, sample.T_world_camera)
          .bindOptionalPose(10, sample.odometry)
          .bindReal(17, sample.weight)
          .bindBlob(18, bowBlob(sample.bow))
          .run();
    }
    const FeatureSet& f = *sample.features;
    Query(insert_features)
        .bindInteger(1, id)
        .bindText(2, f.descriptor_kind.name)
        .bindInteger(3, f.descriptor_kind.bits)
        .bindText(4, metricName(f.descriptor_kind.metric))
        .bindInteger(5, f.pyramid.levels)
        .bindReal(6, f.pyramid.scale_factor)
        .bindReal(7, f.disparity_sigma)
        .bindInteger(8, static_cast<std::int64_t>(f.keypoints.size()))
        .bindBlob(9, keypointsBlob(f.keypoints))
        .bindInteger(10, f.descriptors.rows)
        .bindInteger(11, f.descriptors.cols)
        .bindBlob(12, descriptorsBlob(f.descriptors))
        .bindBlob(13, floatsBlob(f.depth))
        .bindBlob(14, floatsBlob(f.right_u))
        .bindBlob(15, wordsBlob(f.words))
        .run();
    for (const auto& [feature, point] : location.points_camera)
      Query(insert_point)
          .bindInteger(1, id)
          .bindInteger(2, feature)
          .bindReal(3, point.x())
          .bindReal(4, point.y())
          .bindReal(5, point.z())
          .run();
  }

  void insertLink(const MemoryLink& link) const {
    Query query(upsert_link);
    query.bindInteger(1, key(link.from))
        .bindInteger(2, key(link.to))
        .bindText(3, linkKindName(link.kind))
        .bindReal(4, link.weight)
        .bindOptionalPose(5, link.T_from_to)
        .bindOptionalCovariance(12, link.covariance)
        .run();
  }

  std::vector<SampleId> storedNeighbours(SampleId id) const {
    std::vector<SampleId> neighbours;
    Query query(select_neighbours);
    query.bindInteger(1, key(id));
    while (query.step())
      neighbours.push_back(sampleId(query.integer(0)));
    return neighbours;
  }

  // Null when `id` is not stored.
  std::shared_ptr<MemoryLocation> readLocation(SampleId id) const {
    const std::int64_t stored = key(id);
    auto location = std::make_shared<MemoryLocation>();
    Sample& sample = location->sample;
    {
      Query query(select_location);
      query.bindInteger(1, stored);
      if (!query.step()) return nullptr;
      sample.id = id;
      sample.stamp = query.real(0);
      sample.T_world_camera = query.pose(1);
      if (!query.isNull(8)) sample.odometry = query.pose(8);
      sample.weight = query.real(15);
      sample.bow = bowFrom(query.blob(16, "locations.bow of location " + std::to_string(stored)));
    }
    sample.features = readFeatures(stored);
    Query query(select_points);
    query.bindInteger(1, stored);
    while (query.step())
      location->points_camera.emplace_back(static_cast<FeatureIndex>(query.integer(0)),
                                           Eigen::Vector3d(query.real(1), query.real(2), query.real(3)));
    return location;
  }

  std::vector<MemoryLink> readLinks(SampleId id) const {
    std::vector<MemoryLink> links;
    Query query(select_links);
    query.bindInteger(1, key(id));
    while (query.step()) {
      MemoryLink& link = links.emplace_back();
      link.from = sampleId(query.integer(0));
      link.to = sampleId(query.integer(1));
      link.kind = linkKindNamed(query.text(2));
      link.weight = query.real(3);
      if (!query.isNull(4)) link.T_from_to = query.pose(4);
      if (!query.isNull(11))
        link.covariance =
            covarianceFrom(query.blob(11, "links.covariance of " + std::to_string(link.from.value) + " -> " +
                                              std::to_string(link.to.value)));
    }
    return links;
  }

  // Declared first, so destroyed last: the statements are finalised before the connection closes.
  Connection connection;
  Statement insert_location{
      db(),
      "INSERT INTO locations (id, stamp, tx, ty, tz, qx, qy, qz, qw, odom_tx, odom_ty, "
      "odom_tz, odom_qx, odom_qy, odom_qz, odom_qw, weight, bow) VALUES (?1, ?2, ?3, ?4, "
      "?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18)"};
  Statement insert_features{
      db(),
      "INSERT INTO features (location_id, descriptor_name, descriptor_bits, "
      "descriptor_metric, pyramid_levels, pyramid_scale_factor, disparity_sigma, "
      "keypoint_count, keypoints, descriptor_rows, descriptor_bytes, descriptors, depth, "
      "right_u, words) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, "
      "?14, ?15)"};
  Statement insert_point{db(),
                         "INSERT INTO points (location_id, feature, x, y, z) VALUES (?1, ?2, ?3, ?4, ?5)"};
  // Its features and points go with it (ON DELETE CASCADE).
  Statement delete_location{db(), "DELETE FROM locations WHERE id = ?1"};
  Statement upsert_link{
      db(),
      "INSERT OR REPLACE INTO links (from_id, to_id, kind, weight, tx, ty, tz, qx, qy, qz, qw, "
      "covariance) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)"};
  // The links of a retrieved location whose other end is not stored either.
  Statement delete_unanchored_links{
      db(),
      "DELETE FROM links WHERE (from_id = ?1 AND to_id NOT IN (SELECT id FROM "
      "locations)) OR (to_id = ?1 AND from_id NOT IN (SELECT id FROM locations))"};
  Statement select_neighbours{db(),
                              "SELECT to_id FROM links WHERE from_id = ?1 UNION SELECT from_id FROM links "
                              "WHERE to_id = ?1 ORDER BY 1"};
  Statement write_meta{db(), "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)"};
  Statement select_location{db(),
                            "SELECT stamp, tx, ty, tz, qx, qy, qz, qw, odom_tx, odom_ty, odom_tz, odom_qx, "
                            "odom_qy, odom_qz, odom_qw, weight, bow FROM locations WHERE id = ?1"};
  Statement select_features{
      db(),
      "SELECT descriptor_name, descriptor_bits, descriptor_metric, pyramid_levels, "
      "pyramid_scale_factor, disparity_sigma, keypoint_count, keypoints, descriptor_rows, "
      "descriptor_bytes, descriptors, depth, right_u, words FROM features WHERE "
      "location_id = ?1"};
  Statement select_points{db(),
                          "SELECT feature, x, y, z FROM points WHERE location_id = ?1 ORDER BY feature"};
  Statement select_links{
      db(),
      "SELECT from_id, to_id, kind, weight, tx, ty, tz, qx, qy, qz, qw, covariance FROM links "
      "WHERE from_id = ?1 OR to_id = ?1 ORDER BY from_id, to_id, kind"};

 private:
  std::shared_ptr<const FeatureSet> readFeatures(std::int64_t id) const {
    Query query(select_features);
    query.bindInteger(1, id);
    const std::string which = "location " + std::to_string(id);
    // The foreign key and one transaction per batch make a missing row a damaged file, never a race.
    if (!query.step()) throw std::runtime_error("long-term memory: " + which + " has no features row");
    auto features = std::make_shared<FeatureSet>();
    features->descriptor_kind.name = query.text(0);
    features->descriptor_kind.bits = static_cast<int>(query.integer(1));
    features->descriptor_kind.metric = metricNamed(query.text(2));
    features->pyramid =
        ScalePyramid::make(static_cast<int>(query.integer(3)), static_cast<float>(query.real(4)));
    features->disparity_sigma = static_cast<float>(query.real(5));
    features->keypoints = keypointsFrom(query.blob(7, "features.keypoints of " + which),
                                        static_cast<std::size_t>(query.integer(6)));
    features->descriptors =
        descriptorsFrom(query.blob(10, "features.descriptors of " + which),
                        static_cast<int>(query.integer(8)), static_cast<int>(query.integer(9)));
    features->depth = floatsFrom(query.blob(11, "features.depth of " + which));
    features->right_u = floatsFrom(query.blob(12, "features.right_u of " + which));
    features->words = wordsFrom(query.blob(13, "features.words of " + which));
    return features;
  }
};

namespace {
SqliteLongTermMemory::Options optionsFrom(Parameters& p) {
  SqliteLongTermMemory::Options options;
  options.file = p.get<std::string>("file", "");
  options.keep_existing = p.get<bool>("keep_existing", false);
  const std::string synchronous = p.get<std::string>(
      "synchronous", "normal", [](const std::string& v) { return v == "normal" || v == "full"; },
      "\"normal\" or \"full\"");
  options.synchronous = synchronous == "full" ? SqliteLongTermMemory::Synchronous::kFull
                                              : SqliteLongTermMemory::Synchronous::kNormal;
  return options;
}
}  // namespace

SqliteLongTermMemory::SqliteLongTermMemory(const Options& options)
    : options_(options), database_(std::make_unique<Database>(file(), options)) {
  descriptor_kind_ = storedDescriptorKind(database_->db());
  LongTermMemoryIndex index = readIndex(database_->db());
  if (!index.neighbours.empty()) {
    snapshots_.publish(std::move(index));
    // Opened on the start-up thread; the memory thread publishes from now on.
    snapshots_.releaseWriter();
  }
}

SqliteLongTermMemory::SqliteLongTermMemory(Parameters& parameters)
    : SqliteLongTermMemory(optionsFrom(parameters)) {}

SqliteLongTermMemory::~SqliteLongTermMemory() = default;

std::string SqliteLongTermMemory::file() const {
  return options_.file.empty() ? kInMemory : options_.file;
}

void SqliteLongTermMemory::apply(const LongTermMemoryChange& change) {
  const std::optional<DescriptorKind> kind = checkedBatchKind(change, descriptor_kind_, file());
  const Database& database = *database_;
  LongTermMemoryIndex next = snapshots_.latest()->value;
  std::set<SampleId> touched;  // ids whose neighbours may have changed (those not stored are skipped)

  Transaction transaction(database.db(), "BEGIN IMMEDIATE");
  for (const auto& location : change.transferred) {
    const SampleId id = location->sample.id;
    Query(database.delete_location).bindInteger(1, key(id)).run();
    database.insertLocation(*location);
    next.neighbours[id];
    touched.insert(id);
  }
  if (kind != descriptor_kind_) {
    Query(database.write_meta).bindText(1, "descriptor_name").bindText(2, kind->name).run();
    Query(database.write_meta).bindText(1, "descriptor_bits").bindText(2, std::to_string(kind->bits)).run();
    Query(database.write_meta).bindText(1, "descriptor_metric").bindText(2, metricName(kind->metric)).run();
  }
  for (const MemoryLink& link : change.links) {
    if (!next.contains(link.from) && !next.contains(link.to)) continue;
    database.insertLink(link);
    touched.insert(link.from);
    touched.insert(link.to);
  }
  for (const SampleId id : change.retrieved) {
    Query(database.delete_location).bindInteger(1, key(id)).run();
    // Only links no stored location has go, so no stored location's neighbours change here.
    Query(database.delete_unanchored_links).bindInteger(1, key(id)).run();
    next.neighbours.erase(id);
  }
  // Read inside the transaction, so that a failure leaves both the file and the published index as they were.
  for (const SampleId id : touched)
    if (auto it = next.neighbours.find(id); it != next.neighbours.end())
      it->second = database.storedNeighbours(id);
  transaction.commit();

  descriptor_kind_ = kind;
  snapshots_.publish(std::move(next));
}

std::vector<RetrievedLocation> SqliteLongTermMemory::load(const std::vector<SampleId>& ids) const {
  std::vector<RetrievedLocation> retrieved;
  if (ids.empty()) return retrieved;
  const Database& database = *database_;
  // One read transaction: one lock for all the statements instead of one each.
  Transaction transaction(database.db(), "BEGIN");
  for (const SampleId id : ids) {
    if (!storable(id)) continue;
    std::shared_ptr<MemoryLocation> location = database.readLocation(id);
    if (!location) continue;
    retrieved.push_back(RetrievedLocation{std::move(location), database.readLinks(id)});
  }
  transaction.commit();
  return retrieved;
}

std::string SqliteLongTermMemory::descriptorRefusal(const DescriptorKind& kind) const {
  if (!kind.binary()) return "it stores binary descriptors (rows of bytes) only";
  if (descriptor_kind_ && *descriptor_kind_ != kind)
    return file() + " holds locations with " + describe(*descriptor_kind_) +
           " descriptors (kept with keep_existing: true); name another file or set keep_existing: false";
  return {};
}

void SqliteLongTermMemory::registerWith(ComponentRegistry& registry) {
  registry.add<LongTermMemory, SqliteLongTermMemory>(
      "sqlite_long_term_memory", "DS: long-term memory of locations and their links in an SQLite file (WAL)");
}

}  // namespace modslam
