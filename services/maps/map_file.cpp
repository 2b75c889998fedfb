#include "services/maps/map_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <set>
#include <unistd.h>

#include "components/storage/sqlite_support.hpp"
#include "core/timing/stopwatch.hpp"

namespace modslam {
namespace {

using namespace sqlite;

constexpr const char* kFormatName = "modslam map";
constexpr std::uint64_t kNoLandmark = std::numeric_limits<std::uint64_t>::max();

constexpr const char* kSchema = R"sql(
CREATE TABLE meta (
  key TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE keyframes (
  id INTEGER PRIMARY KEY,
  stamp REAL NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
  qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL, qw REAL NOT NULL,
  odom_tx REAL, odom_ty REAL, odom_tz REAL, odom_qx REAL, odom_qy REAL, odom_qz REAL, odom_qw REAL,
  weight REAL NOT NULL,
  parent INTEGER,
  bow BLOB,
  pyramid_levels INTEGER NOT NULL,
  pyramid_scale_factor REAL NOT NULL,
  disparity_sigma REAL NOT NULL,
  keypoint_count INTEGER NOT NULL,
  keypoints BLOB NOT NULL,
  descriptors BLOB NOT NULL,
  depth BLOB NOT NULL,
  right_u BLOB NOT NULL,
  words BLOB NOT NULL,
  landmarks BLOB NOT NULL
);
CREATE TABLE covisibility (
  keyframe INTEGER NOT NULL REFERENCES keyframes(id),
  rank INTEGER NOT NULL,
  other INTEGER NOT NULL REFERENCES keyframes(id),
  weight INTEGER NOT NULL,
  PRIMARY KEY (keyframe, rank)
) WITHOUT ROWID;
CREATE TABLE points (
  id INTEGER PRIMARY KEY,
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
  descriptor BLOB NOT NULL,
  view_x REAL NOT NULL, view_y REAL NOT NULL, view_z REAL NOT NULL,
  min_distance REAL NOT NULL,
  max_distance REAL NOT NULL,
  reference_keyframe INTEGER NOT NULL,
  visible INTEGER NOT NULL,
  found INTEGER NOT NULL
);
CREATE TABLE observations (
  point INTEGER NOT NULL REFERENCES points(id),
  rank INTEGER NOT NULL,
  keyframe INTEGER NOT NULL REFERENCES keyframes(id),
  feature INTEGER NOT NULL,
  PRIMARY KEY (point, rank)
) WITHOUT ROWID;
CREATE TABLE retired_keyframes (
  id INTEGER PRIMARY KEY,
  parent INTEGER NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
  qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL, qw REAL NOT NULL
);
CREATE TABLE loop_edges (
  rank INTEGER PRIMARY KEY,
  from_id INTEGER NOT NULL,
  to_id INTEGER NOT NULL,
  weight REAL NOT NULL,
  tx REAL, ty REAL, tz REAL, qx REAL, qy REAL, qz REAL, qw REAL,
  covariance BLOB
);
CREATE TABLE vocabulary (
  component TEXT PRIMARY KEY NOT NULL,
  contents BLOB NOT NULL
) WITHOUT ROWID;
)sql";

[[noreturn]] void refuse(const std::filesystem::path& file, const std::string& why) {
  throw std::runtime_error("map file " + file.string() + ": " + why);
}

std::string exact(double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

class Connection {
 public:
  Connection(const std::filesystem::path& file, int flags) {
    const int rc = sqlite3_open_v2(file.c_str(), &db_, flags | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
      const std::string message = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close_v2(db_);
      refuse(file, "cannot open: " + message);
    }
  }
  ~Connection() { sqlite3_close_v2(db_); }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  sqlite3* get() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
};

std::vector<std::uint8_t> landmarksBlob(const std::vector<LandmarkId>& landmarks) {
  BlobWriter blob(landmarks.size() * sizeof(std::uint64_t));
  for (const LandmarkId id : landmarks)
    blob.put(id.valid() ? id.value : kNoLandmark);
  return std::move(blob.bytes());
}

std::vector<LandmarkId> landmarksFrom(BlobReader blob) {
  std::vector<LandmarkId> landmarks(blob.count(sizeof(std::uint64_t)));
  for (LandmarkId& id : landmarks)
    if (const auto stored = blob.get<std::uint64_t>(); stored != kNoLandmark) id = LandmarkId(stored);
  return landmarks;
}

void putMeta(sqlite3* db, const std::string& key, const std::string& value) {
  Statement statement(db, "INSERT INTO meta (key, value) VALUES (?1, ?2)");
  Query(statement).bindText(1, key).bindText(2, value).run();
}

void writeMeta(sqlite3* db, const SavedMap& saved) {
  putMeta(db, "format", kFormatName);
  putMeta(db, "format_version", std::to_string(kMapFileFormatVersion));
  putMeta(db, "composition", saved.composition);
  const MapCamera& c = saved.camera;
  putMeta(db, "camera_width", std::to_string(c.width));
  putMeta(db, "camera_height", std::to_string(c.height));
  putMeta(db, "camera_fx", exact(c.fx));
  putMeta(db, "camera_fy", exact(c.fy));
  putMeta(db, "camera_cx", exact(c.cx));
  putMeta(db, "camera_cy", exact(c.cy));
  putMeta(db, "camera_bf", exact(c.bf));
  if (saved.descriptors) {
    putMeta(db, "descriptor_name", saved.descriptors->name);
    putMeta(db, "descriptor_bits", std::to_string(saved.descriptors->bits));
    putMeta(db, "descriptor_metric", metricName(saved.descriptors->metric));
  }
  putMeta(db, "next_sample_id", std::to_string(saved.next_sample_id));
  putMeta(db, "next_landmark_id", std::to_string(saved.next_landmark_id));
  if (saved.map.newest_keyframe.valid())
    putMeta(db, "newest_keyframe", std::to_string(saved.map.newest_keyframe.value));
  putMeta(db, "correction_epoch", std::to_string(saved.map.correction_epoch));
}

void writeKeyframes(sqlite3* db, const SavedMap& saved) {
  const std::map<SampleId, const BowVector*> bags = [&] {
    std::map<SampleId, const BowVector*> out;
    for (const auto& [id, bow] : saved.keyframe_bags)
      out.emplace(id, &bow);
    return out;
  }();
  Statement insert(db,
                   "INSERT INTO keyframes (id, stamp, tx, ty, tz, qx, qy, qz, qw, odom_tx, odom_ty, odom_tz, "
                   "odom_qx, odom_qy, odom_qz, odom_qw, weight, parent, bow, pyramid_levels, "
                   "pyramid_scale_factor, disparity_sigma, keypoint_count, keypoints, descriptors, depth, "
                   "right_u, words, landmarks) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, "
                   "?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29)");
  Statement covisible(db, "INSERT INTO covisibility (keyframe, rank, other, weight) VALUES (?1, ?2, ?3, ?4)");
  saved.map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& stored) {
    const Keyframe& keyframe = *stored;
    const Sample& sample = keyframe.sample;
    const SampleId id = sample.id;
    if (!sample.features)
      throw std::invalid_argument("keyframe " + std::to_string(id.value) + " has no features");
    const FeatureSet& f = *sample.features;
    if (!saved.descriptors || f.descriptor_kind != *saved.descriptors)
      throw std::invalid_argument("keyframe " + std::to_string(id.value) + " has " +
                                  describe(f.descriptor_kind) + " descriptors, not the map's");
    Query query(insert);
    query.bindInteger(1, key(id)).bindReal(2, sample.stamp).bindPose(3, sample.T_world_camera);
    query.bindOptionalPose(10, sample.odometry).bindReal(17, sample.weight);
    if (keyframe.parent.valid())
      query.bindInteger(18, key(keyframe.parent));
    else
      query.bindNull(18);
    if (const auto bag = bags.find(id); bag != bags.end())
      query.bindBlob(19, bowBlob(*bag->second));
    else
      query.bindNull(19);
    query.bindInteger(20, f.pyramid.levels)
        .bindReal(21, f.pyramid.scale_factor)
        .bindReal(22, f.disparity_sigma)
        .bindInteger(23, static_cast<std::int64_t>(f.size()))
        .bindBlob(24, keypointsBlob(f.keypoints))
        .bindBlob(25, descriptorsBlob(f.descriptors))
        .bindBlob(26, floatsBlob(f.depth))
        .bindBlob(27, floatsBlob(f.right_u))
        .bindBlob(28, wordsBlob(f.words))
        .bindBlob(29, landmarksBlob(keyframe.landmarks ? *keyframe.landmarks : std::vector<LandmarkId>()))
        .run();
    for (std::size_t rank = 0; rank < keyframe.covisible.size(); ++rank)
      Query(covisible)
          .bindInteger(1, key(id))
          .bindInteger(2, static_cast<std::int64_t>(rank))
          .bindInteger(3, key(keyframe.covisible[rank].id))
          .bindInteger(4, keyframe.covisible[rank].shared_landmarks)
          .run();
  });
}

void writePoints(sqlite3* db, const SavedMap& saved) {
  Statement insert(db,
                   "INSERT INTO points (id, x, y, z, descriptor, view_x, view_y, view_z, min_distance, "
                   "max_distance, reference_keyframe, visible, found) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, "
                   "?8, ?9, ?10, ?11, ?12, ?13)");
  Statement observe(db, "INSERT INTO observations (point, rank, keyframe, feature) VALUES (?1, ?2, ?3, ?4)");
  const int bytes = saved.descriptors ? saved.descriptors->bytes() : 0;
  saved.map.points.forEach([&](const std::shared_ptr<const MapPoint>& stored) {
    const MapPoint& point = *stored;
    const Landmark& l = point.landmark;
    const LandmarkId id = l.id;
    if (l.descriptor.rows != 1 || l.descriptor.type() != CV_8UC1 || l.descriptor.cols != bytes)
      throw std::invalid_argument("landmark " + std::to_string(id.value) + "'s descriptor is not one " +
                                  std::to_string(bytes) + "-byte row");
    Query(insert)
        .bindInteger(1, static_cast<std::int64_t>(id.value))
        .bindReal(2, l.position_world.x())
        .bindReal(3, l.position_world.y())
        .bindReal(4, l.position_world.z())
        .bindBlob(5, descriptorsBlob(l.descriptor))
        .bindReal(6, l.mean_viewing_direction.x())
        .bindReal(7, l.mean_viewing_direction.y())
        .bindReal(8, l.mean_viewing_direction.z())
        .bindReal(9, l.min_distance)
        .bindReal(10, l.max_distance)
        .bindInteger(11, key(l.reference_sample))
        .bindInteger(12, l.visible_count)
        .bindInteger(13, l.found_count)
        .run();
    for (std::size_t rank = 0; rank < point.observations.size(); ++rank)
      Query(observe)
          .bindInteger(1, static_cast<std::int64_t>(id.value))
          .bindInteger(2, static_cast<std::int64_t>(rank))
          .bindInteger(3, key(point.observations[rank].sample))
          .bindInteger(4, point.observations[rank].feature)
          .run();
  });
}

void writeRest(sqlite3* db, const SavedMap& saved) {
  Statement retire(
      db,
      "INSERT INTO retired_keyframes (id, parent, tx, ty, tz, qx, qy, qz, qw) VALUES (?1, ?2, ?3, "
      "?4, ?5, ?6, ?7, ?8, ?9)");
  // A retired keyframe holds no id of its own: every id the map may have allocated is looked up.
  for (std::uint64_t n = 0; n < saved.next_sample_id; ++n)
    if (const auto retired = saved.map.retired.get(SampleId(n)))
      Query(retire)
          .bindInteger(1, key(SampleId(n)))
          .bindInteger(2, key(retired->parent))
          .bindPose(3, retired->T_parent_keyframe)
          .run();
  Statement edge(
      db,
      "INSERT INTO loop_edges (rank, from_id, to_id, weight, tx, ty, tz, qx, qy, qz, qw, covariance) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)");
  for (std::size_t rank = 0; rank < saved.loop_edges.size(); ++rank) {
    const C6SampleSample& e = saved.loop_edges[rank];
    Query query(edge);
    query.bindInteger(1, static_cast<std::int64_t>(rank))
        .bindInteger(2, key(e.from))
        .bindInteger(3, key(e.to))
        .bindReal(4, e.weight)
        .bindOptionalPose(5, e.T_from_to)
        .bindOptionalCovariance(12, e.covariance)
        .run();
  }
  if (!saved.vocabulary_component.empty()) {
    Statement vocabulary(db, "INSERT INTO vocabulary (component, contents) VALUES (?1, ?2)");
    Query(vocabulary).bindText(1, saved.vocabulary_component).bindBlob(2, saved.vocabulary).run();
  }
}

// The data of `file` on disk before the rename makes it the map (and the rename on disk after it).
void flushToDisk(const std::filesystem::path& file, bool directory) {
  const int fd = ::open(file.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) refuse(file, std::string("cannot open to flush: ") + std::strerror(errno));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) refuse(file, std::string("cannot flush to disk: ") + std::strerror(errno));
}

std::string requiredMeta(sqlite3* db, const std::filesystem::path& file, const std::string& key) {
  const std::optional<std::string> value = metaValue(db, key);
  if (!value) refuse(file, "meta has no " + key);
  return *value;
}

template <class Number>
Number metaNumber(sqlite3* db, const std::filesystem::path& file, const std::string& key) {
  const std::string text = requiredMeta(db, file, key);
  try {
    if constexpr (std::is_floating_point_v<Number>)
      return static_cast<Number>(std::stod(text));
    else
      return static_cast<Number>(std::stoull(text));
  } catch (const std::exception&) {
    refuse(file, "meta " + key + " is '" + text + "', not a number");
  }
}

void readKeyframes(sqlite3* db, SavedMap& saved) {
  PersistentTable<SampleId, Keyframe>::Editor keyframes(saved.map.keyframes);
  Statement select(
      db,
      "SELECT id, stamp, tx, ty, tz, qx, qy, qz, qw, odom_tx, odom_ty, odom_tz, odom_qx, odom_qy, "
      "odom_qz, odom_qw, weight, parent, bow, pyramid_levels, pyramid_scale_factor, "
      "disparity_sigma, keypoint_count, keypoints, descriptors, depth, right_u, words, landmarks "
      "FROM keyframes ORDER BY id");
  Query query(select);
  std::map<SampleId, Keyframe> loaded;
  while (query.step()) {
    Keyframe keyframe;
    Sample& sample = keyframe.sample;
    sample.id = sampleId(query.integer(0));
    const std::string which = "keyframe " + std::to_string(sample.id.value);
    sample.stamp = query.real(1);
    sample.T_world_camera = query.pose(2);
    if (!query.isNull(9)) sample.odometry = query.pose(9);
    sample.weight = query.real(16);
    if (!query.isNull(17)) keyframe.parent = sampleId(query.integer(17));
    if (!query.isNull(18))
      saved.keyframe_bags.emplace_back(sample.id, bowFrom(query.blob(18, which + " bow")));
    auto features = std::make_shared<FeatureSet>();
    features->descriptor_kind = *saved.descriptors;
    features->pyramid =
        ScalePyramid::make(static_cast<int>(query.integer(19)), static_cast<float>(query.real(20)));
    features->disparity_sigma = static_cast<float>(query.real(21));
    const auto count = static_cast<std::size_t>(query.integer(22));
    features->keypoints = keypointsFrom(query.blob(23, which + " keypoints"), count);
    features->descriptors = descriptorsFrom(query.blob(24, which + " descriptors"), static_cast<int>(count),
                                            saved.descriptors->bytes());
    features->depth = floatsFrom(query.blob(25, which + " depth"));
    features->right_u = floatsFrom(query.blob(26, which + " right_u"));
    features->words = wordsFrom(query.blob(27, which + " words"));
    auto landmarks = landmarksFrom(query.blob(28, which + " landmarks"));
    const auto sized = [count](std::size_t n) { return n == 0 || n == count; };
    if (!sized(features->depth.size()) || !sized(features->right_u.size()) ||
        !sized(features->words.size()) || landmarks.size() != count)
      throw std::runtime_error(which + ": its depth, right_u, words or landmarks do not match its " +
                               std::to_string(count) + " keypoints");
    sample.features = std::move(features);
    keyframe.landmarks = std::make_shared<const std::vector<LandmarkId>>(std::move(landmarks));
    loaded.emplace(sample.id, std::move(keyframe));
  }
  Statement covisible(db, "SELECT keyframe, other, weight FROM covisibility ORDER BY keyframe, rank");
  Query edges(covisible);
  while (edges.step()) {
    const auto it = loaded.find(sampleId(edges.integer(0)));
    if (it == loaded.end()) continue;
    it->second.covisible.push_back({sampleId(edges.integer(1)), static_cast<int>(edges.integer(2))});
  }
  for (auto& [id, keyframe] : loaded)  // in id order, as the store keeps children
    if (keyframe.parent.valid())
      if (const auto parent = loaded.find(keyframe.parent); parent != loaded.end())
        parent->second.children.push_back(id);
  for (auto& [id, keyframe] : loaded)
    keyframes.set(id, std::make_shared<const Keyframe>(std::move(keyframe)));
  saved.map.keyframes = std::move(keyframes).commit();
}

void readPoints(sqlite3* db, SavedMap& saved) {
  std::map<LandmarkId, MapPoint> loaded;
  Statement select(db,
                   "SELECT id, x, y, z, descriptor, view_x, view_y, view_z, min_distance, max_distance, "
                   "reference_keyframe, visible, found FROM points ORDER BY id");
  Query query(select);
  const int bytes = saved.descriptors ? saved.descriptors->bytes() : 0;
  while (query.step()) {
    MapPoint point;
    Landmark& l = point.landmark;
    l.id = LandmarkId(static_cast<std::uint64_t>(query.integer(0)));
    l.position_world = {query.real(1), query.real(2), query.real(3)};
    l.descriptor =
        descriptorsFrom(query.blob(4, "point " + std::to_string(l.id.value) + " descriptor"), 1, bytes);
    l.mean_viewing_direction = {query.real(5), query.real(6), query.real(7)};
    l.min_distance = query.real(8);
    l.max_distance = query.real(9);
    l.reference_sample = sampleId(query.integer(10));
    l.visible_count = static_cast<std::uint32_t>(query.integer(11));
    l.found_count = static_cast<std::uint32_t>(query.integer(12));
    loaded.emplace(l.id, std::move(point));
  }
  Statement observations(db, "SELECT point, keyframe, feature FROM observations ORDER BY point, rank");
  Query observed(observations);
  while (observed.step()) {
    const LandmarkId id(static_cast<std::uint64_t>(observed.integer(0)));
    const auto it = loaded.find(id);
    if (it == loaded.end()) continue;
    it->second.observations.push_back(
        {id, sampleId(observed.integer(1)), static_cast<FeatureIndex>(observed.integer(2))});
  }
  PersistentTable<LandmarkId, MapPoint>::Editor points(saved.map.points);
  for (auto& [id, point] : loaded)
    points.set(id, std::make_shared<const MapPoint>(std::move(point)));
  saved.map.points = std::move(points).commit();
}

void readRest(sqlite3* db, SavedMap& saved) {
  PersistentTable<SampleId, RetiredKeyframe>::Editor retired(saved.map.retired);
  Statement select(db, "SELECT id, parent, tx, ty, tz, qx, qy, qz, qw FROM retired_keyframes ORDER BY id");
  Query query(select);
  while (query.step())
    retired.set(sampleId(query.integer(0)), std::make_shared<const RetiredKeyframe>(
                                                RetiredKeyframe{sampleId(query.integer(1)), query.pose(2)}));
  saved.map.retired = std::move(retired).commit();

  Statement edges(
      db,
      "SELECT from_id, to_id, weight, tx, ty, tz, qx, qy, qz, qw, covariance FROM loop_edges ORDER BY "
      "rank");
  Query edge(edges);
  while (edge.step()) {
    C6SampleSample e;
    e.kind = C6SampleSample::Kind::kLoopConstraint;
    e.from = sampleId(edge.integer(0));
    e.to = sampleId(edge.integer(1));
    e.weight = edge.real(2);
    if (!edge.isNull(3)) e.T_from_to = edge.pose(3);
    if (!edge.isNull(10)) e.covariance = covarianceFrom(edge.blob(10, "loop edge covariance"));
    saved.loop_edges.push_back(e);
  }
  Statement vocabulary(db, "SELECT component, contents FROM vocabulary");
  Query words(vocabulary);
  if (words.step()) {
    saved.vocabulary_component = words.text(0);
    BlobReader contents = words.blob(1, "vocabulary contents");
    const std::uint8_t* bytes = contents.take(contents.size());
    saved.vocabulary.assign(bytes, bytes + contents.size());
  }
}

}  // namespace

MapFileWrite saveMap(const SavedMap& saved, const std::filesystem::path& file) {
  Stopwatch watch;
  const std::filesystem::path temporary = file.string() + ".tmp";
  std::error_code ignored;
  std::filesystem::remove(temporary, ignored);  // a previous save killed half way
  try {
    {
      Connection connection(temporary, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
      sqlite3* db = connection.get();
      // A new file written whole: no journal is needed (an interrupted write is an unfinished .tmp, never
      // the map); the flush below makes it durable before the rename.
      execute(db, "PRAGMA journal_mode = OFF");
      execute(db, "PRAGMA synchronous = OFF");
      Transaction transaction(db, "BEGIN");
      execute(db, kSchema);
      writeMeta(db, saved);
      writeKeyframes(db, saved);
      writePoints(db, saved);
      writeRest(db, saved);
      transaction.commit();
    }
    flushToDisk(temporary, false);
    std::filesystem::rename(temporary, file);
    const std::filesystem::path directory = file.has_parent_path() ? file.parent_path() : ".";
    flushToDisk(directory, true);
  } catch (const std::exception& e) {
    std::filesystem::remove(temporary, ignored);
    refuse(file, std::string("not saved: ") + e.what());
  }
  return {std::filesystem::file_size(file), watch.lapMs()};
}

SavedMap loadMap(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file)) refuse(file, "no such file");
  // Read-only: loading never writes a byte of the file (a map used for localisation stays identical).
  Connection connection(file, SQLITE_OPEN_READONLY);
  sqlite3* db = connection.get();
  try {
    std::set<std::string> tables;
    {
      Statement statement(db, "SELECT name FROM sqlite_master WHERE type = 'table'");
      Query query(statement);
      while (query.step())
        tables.insert(query.text(0));
    }
    if (!tables.count("meta") || metaValue(db, "format").value_or("") != kFormatName)
      refuse(file, "not a modslam map file (no meta table naming the format '" + std::string(kFormatName) +
                       "'); a long-term memory database is not a map");
    const std::string version = requiredMeta(db, file, "format_version");
    if (version != std::to_string(kMapFileFormatVersion))
      refuse(file, "map format version " + version + ", this build reads version " +
                       std::to_string(kMapFileFormatVersion) + " only");
    SavedMap saved;
    saved.composition = requiredMeta(db, file, "composition");
    saved.camera.width = metaNumber<int>(db, file, "camera_width");
    saved.camera.height = metaNumber<int>(db, file, "camera_height");
    saved.camera.fx = metaNumber<double>(db, file, "camera_fx");
    saved.camera.fy = metaNumber<double>(db, file, "camera_fy");
    saved.camera.cx = metaNumber<double>(db, file, "camera_cx");
    saved.camera.cy = metaNumber<double>(db, file, "camera_cy");
    saved.camera.bf = metaNumber<double>(db, file, "camera_bf");
    if (const auto name = metaValue(db, "descriptor_name")) {
      DescriptorKind kind;
      kind.name = *name;
      kind.bits = metaNumber<int>(db, file, "descriptor_bits");
      kind.metric = metricNamed(requiredMeta(db, file, "descriptor_metric"));
      saved.descriptors = kind;
    }
    saved.next_sample_id = metaNumber<std::uint64_t>(db, file, "next_sample_id");
    saved.next_landmark_id = metaNumber<std::uint64_t>(db, file, "next_landmark_id");
    if (metaValue(db, "newest_keyframe"))
      saved.map.newest_keyframe = SampleId(metaNumber<std::uint64_t>(db, file, "newest_keyframe"));
    saved.map.correction_epoch = metaNumber<std::uint64_t>(db, file, "correction_epoch");
    if (saved.descriptors) readKeyframes(db, saved);
    readPoints(db, saved);
    readRest(db, saved);
    return saved;
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    if (message.rfind("map file ", 0) == 0) throw;
    refuse(file, message);
  }
}

std::string incompatibility(const SavedMap& saved, const std::string& composition, const MapCamera& camera,
                            const DescriptorKind& descriptors) {
  if (saved.composition != composition)
    return "the map was made by the " + saved.composition + " composition, this one is " + composition;
  const MapCamera& m = saved.camera;
  if (m.width != camera.width || m.height != camera.height)
    return "the map's camera is " + std::to_string(m.width) + "x" + std::to_string(m.height) +
           " pixels, this one " + std::to_string(camera.width) + "x" + std::to_string(camera.height);
  // Calibrations written as text round-trip exactly; a difference beyond this is another camera.
  const auto differs = [](double a, double b) { return std::abs(a - b) > 1e-6 * std::max(1.0, std::abs(a)); };
  const std::pair<const char*, std::pair<double, double>> parameters[] = {
      {"fx", {m.fx, camera.fx}},
      {"fy", {m.fy, camera.fy}},
      {"cx", {m.cx, camera.cx}},
      {"cy", {m.cy, camera.cy}},
      {"baseline x fx", {m.bf, camera.bf}}};
  for (const auto& [name, values] : parameters)
    if (differs(values.first, values.second))
      return std::string("the map's camera has ") + name + " " + exact(values.first) + ", this one " +
             exact(values.second) + ": another camera or calibration";
  if (saved.descriptors && *saved.descriptors != descriptors)
    return "the map's features are " + describe(*saved.descriptors) +
           ", this composition's extractor gives " + describe(descriptors);
  return {};
}

}  // namespace modslam
