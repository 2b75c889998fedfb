// The map file: one SQLite database holding everything a composition needs to continue a map in another
// process, or to localise in it. Keyframes with their poses, features (keypoints, descriptors, depth, words)
// and per-feature landmarks; landmarks with position, descriptor, viewing direction, scale range, statistics
// and observations; the covisibility graph (in its order) and spanning tree; keyframes culled since, as
// their parent-relative poses; the verified loop edges; the vocabulary (an incremental one's words, or a
// trained one's source and checksum) and each keyframe's bag of words in the keyframe database; the camera
// and descriptor kind; the composition's name; and the file's format version. Tables and meta keys:
// docs/map_file.md.
//
// Saving never blocks tracking: a SavedMap is made of immutable snapshots (the map version, the
// place-recognition version) and written by whoever holds it. saveMap() writes FILE.tmp in one transaction,
// flushes it to disk and renames it over FILE, so a process killed at any moment leaves either the previous
// complete file or the new complete file, never a torn one. loadMap() opens the file read-only and changes
// no byte of it. A file of another format version, or not a map file, is refused with a message that says
// why; incompatibility() says why a map made by another composition, camera or descriptor kind cannot be
// continued.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "components/storage/keyframe_map.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/descriptor.hpp"

namespace modslam {

// The camera tracking used, as the map's geometry depends on it (pixels of every keypoint, depth of every
// landmark's creation): the ideal pinhole image and baseline x fx.
struct MapCamera {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double bf = 0;
};

struct SavedMap {
  std::string composition;  // "orbslam2"
  MapCamera camera;
  std::optional<DescriptorKind> descriptors;  // of every keyframe's features (none in an empty map)
  KeyframeMap map;                            // keyframes, points, retired keyframes (not the corrections)
  std::vector<C6SampleSample> loop_edges;     // every loop the map has closed, oldest first
  std::string vocabulary_component;           // the loop_closing.vocabulary slot's component ("" without)
  std::vector<std::uint8_t> vocabulary;       // its VocabularyVersion::contents()
  // The keyframe database's bag of words per keyframe it holds (keyframes mapped but not yet looked up by
  // loop closing have none; the loader computes theirs).
  std::vector<std::pair<SampleId, BowVector>> keyframe_bags;
  std::uint64_t next_sample_id = 0, next_landmark_id = 0;  // ids the continuing map allocates from
};

// What a map file's format version is; a file of any other is refused.
inline constexpr int kMapFileFormatVersion = 1;

struct MapFileWrite {
  std::uintmax_t bytes = 0;
  double write_ms = 0;  // from opening FILE.tmp to the rename
};

// Throws std::runtime_error (naming the file) when it cannot be written; FILE is then as it was.
MapFileWrite saveMap(const SavedMap& saved, const std::filesystem::path& file);
// Throws std::runtime_error naming the file and what is wrong with it.
SavedMap loadMap(const std::filesystem::path& file);

// Empty when `saved` can be continued by a composition named `composition` with this camera and descriptor
// kind; otherwise why not (the composition, which camera parameter differs and by how much, the kinds).
std::string incompatibility(const SavedMap& saved, const std::string& composition, const MapCamera& camera,
                            const DescriptorKind& descriptors);

}  // namespace modslam
