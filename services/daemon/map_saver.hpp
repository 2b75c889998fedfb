// modslamd's map persistence: one thread that writes map files (services/maps/map_file.hpp) from the
// pipeline's saveable snapshots, so that neither tracking nor the publisher thread waits for a save:
// every autosave period when the map has changed since the last save, on request (the save command, whose
// reply is sent once the file is complete), and once more at stop. Each save replaces its file atomically
// (FILE.tmp, then a rename), so a process killed at any moment leaves the last complete map on disk. An
// empty map (no keyframe: a reset or a map not started yet) is never written over a file.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/timing/stopwatch.hpp"
#include "services/daemon/service_commands.hpp"
#include "services/pipeline/slam_system.hpp"

namespace modslam {

class MapSaver {
 public:
  // The pipeline to save (null before the camera is calibrated); called from the saver's thread.
  using Source = std::function<std::shared_ptr<SlamSystem>()>;
  using Done = std::function<void(const CommandReplyText&)>;

  struct Counters {
    std::uint64_t saves = 0, failures = 0;
    std::optional<SteadyClock::time_point> last_save;
  };

  // `file`: where autosaves and a save without a file go (empty: no autosave). `period` 0: no autosave.
  MapSaver(std::filesystem::path file, std::chrono::milliseconds period, Source source);
  ~MapSaver();
  MapSaver(const MapSaver&) = delete;
  MapSaver& operator=(const MapSaver&) = delete;

  void start();
  // Queues a save to `file` (empty: the default file); `done` is called from the saver's thread.
  void requestSave(std::filesystem::path file, Done done);
  // Finishes queued saves, saves the default file once more if the map changed, joins. Idempotent.
  void stop();

  const std::filesystem::path& file() const { return file_; }
  Counters counters() const;

 private:
  struct Request {
    std::filesystem::path file;
    Done done;
  };
  void run();
  // Saves the current map to `file`; `only_if_changed` skips a map whose version was saved already.
  CommandReplyText save(const std::filesystem::path& file, bool only_if_changed);

  const std::filesystem::path file_;
  const std::chrono::milliseconds period_;
  const Source source_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Request> requests_;
  bool stopping_ = false;
  Counters counters_;
  // The pipeline and map version saved last to file_ (the saver's thread only).
  // (weak: a pipeline replaced since never compares equal to a new one at the same address)
  std::weak_ptr<SlamSystem> saved_pipeline_;
  std::uint64_t saved_version_ = 0;
  std::thread thread_;
};

}  // namespace modslam
