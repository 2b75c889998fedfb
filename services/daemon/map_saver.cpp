#include "services/daemon/map_saver.hpp"

#include "core/logging/log.hpp"
#include "services/maps/map_file.hpp"

namespace modslam {

MapSaver::MapSaver(std::filesystem::path file, std::chrono::milliseconds period, Source source)
    : file_(std::move(file)), period_(period), source_(std::move(source)) {}

MapSaver::~MapSaver() {
  stop();
}

void MapSaver::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
}

void MapSaver::requestSave(std::filesystem::path file, Done done) {
  {
    std::lock_guard lock(mutex_);
    requests_.push_back({std::move(file), std::move(done)});
  }
  wake_.notify_one();
}

void MapSaver::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

MapSaver::Counters MapSaver::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

void MapSaver::run() {
  const bool autosave = !file_.empty() && period_.count() > 0;
  auto next_autosave = SteadyClock::now() + period_;
  std::unique_lock lock(mutex_);
  while (true) {
    if (autosave)
      wake_.wait_until(lock, next_autosave, [&] { return stopping_ || !requests_.empty(); });
    else
      wake_.wait(lock, [&] { return stopping_ || !requests_.empty(); });
    if (!requests_.empty()) {
      Request request = std::move(requests_.front());
      requests_.pop_front();
      lock.unlock();
      const CommandReplyText reply = save(request.file.empty() ? file_ : request.file, false);
      if (request.done) request.done(reply);
      lock.lock();
      continue;
    }
    if (stopping_) break;
    if (autosave && SteadyClock::now() >= next_autosave) {
      lock.unlock();
      save(file_, true);
      next_autosave = SteadyClock::now() + period_;
      lock.lock();
    }
  }
  lock.unlock();
  if (!file_.empty()) save(file_, true);  // the map as the daemon leaves it
}

CommandReplyText MapSaver::save(const std::filesystem::path& file, bool only_if_changed) {
  if (file.empty())
    return {CommandResult::kBadRequest,
            "no map file: modslamd was started without --save-map or --map; "
            "name one (save FILE)"};
  const std::shared_ptr<SlamSystem> pipeline = source_();
  if (!pipeline) return {CommandResult::kUnavailable, "no map yet: the camera is not calibrated"};
  const std::uint64_t version = pipeline->map()->version;
  if (only_if_changed && file == file_ && saved_pipeline_.lock() == pipeline && version == saved_version_)
    return {CommandResult::kOk, "the map has not changed since the last save"};
  try {
    const std::shared_ptr<const SavedMap> saved = pipeline->saveableMap();
    if (!saved) return {CommandResult::kUnavailable, "this composition cannot save its map to a map file"};
    if (saved->map.keyframes.empty())
      return {CommandResult::kUnavailable, "the map is empty (no keyframe yet): nothing saved"};
    const MapFileWrite written = saveMap(*saved, file);
    {
      std::lock_guard lock(mutex_);
      ++counters_.saves;
      counters_.last_save = SteadyClock::now();
    }
    if (file == file_) {
      saved_pipeline_ = pipeline;
      saved_version_ = version;
    }
    char text[256];
    std::snprintf(text, sizeof text, "saved %s: %zu keyframes, %zu landmarks, %.2f MiB in %.0f ms",
                  file.c_str(), saved->map.keyframes.size(), saved->map.points.size(),
                  double(written.bytes) / (1 << 20), written.write_ms);
    log::get("daemon")->info("{}", text);
    return {CommandResult::kOk, text};
  } catch (const std::exception& e) {
    {
      std::lock_guard lock(mutex_);
      ++counters_.failures;
    }
    log::get("daemon")->error("map not saved: {}", e.what());
    return {CommandResult::kFailed, e.what()};
  }
}

}  // namespace modslam
