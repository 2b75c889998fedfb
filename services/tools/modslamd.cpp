// modslamd: the modslam SLAM daemon. Subscribes to the camera topics over Fast DDS, runs the composition of
// --config on them and publishes poses, keyframes, map points, status and stage timings (docs/topics.md)
// until SIGINT or SIGTERM; then it stops cleanly (reception first, every accepted frame tracked and
// published, the map saved, threads joined, participant deleted) and exits 0. It answers service commands
// (modslam_ctl) and keeps its map in a map file (--map, --save-map, --autosave-s). A bad config, map file or
// DDS profile exits 1 with a message saying what is wrong.
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "components/component_catalogue.hpp"
#include "core/logging/log.hpp"
#include "services/daemon/slam_daemon.hpp"
#include "services/dds/termination_signals.hpp"
#include "services/tools/participant_options.hpp"

using namespace modslam;

int main(int argc, char** argv) {
  CLI::App app{"modslam SLAM daemon: camera topics in, poses, map, status and timings out over Fast DDS"};
  std::string config, log_level = "info";
  DaemonOptions options;
  options.participant.name = "modslamd";
  app.add_option("--config", config, "camera/composition config (bringup/config/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  modslam::dds::addParticipantOptions(app, options.participant);
  double autosave_s = 60;
  app.add_option("--map", options.map_file,
                 "a map file to start from (modslam_run --save-map, or an earlier modslamd's): tracking "
                 "relocalises in it from the first frame and continues it")
      ->check(CLI::ExistingFile);
  app.add_option("--save-map", options.save_map_file,
                 "where the map is saved: every --autosave-s while it changes, on the save command and at "
                 "exit, replaced atomically (default: the --map file)");
  app.add_option("--autosave-s", autosave_s,
                 "seconds between saves of a changing map (0: only at exit and "
                 "on the save command)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--localization", options.localization,
               "localisation only: the loaded map is not changed (modslam_ctl mode mapping changes it back)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  options.autosave_period = std::chrono::milliseconds(static_cast<long long>(autosave_s * 1000));

  // Blocked before any thread exists, so every thread (DDS, logging, pipeline) inherits the mask and the
  // stop runs on this thread, not in an asynchronous handler.
  modslam::dds::blockTerminationSignals();

  try {
    log::configure(log_level);
    options.config = config;
    SlamDaemon daemon(options, builtinComponents());
    daemon.start();
    std::optional<int> received;
    while (!(received = modslam::dds::waitForTerminationSignal(std::chrono::seconds(1)))) {
    }
    log::get("daemon")->info("{}: stopping", *received == SIGINT ? "SIGINT" : "SIGTERM");
    daemon.stop();
  } catch (const std::exception& e) {
    std::cerr << "modslamd: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
