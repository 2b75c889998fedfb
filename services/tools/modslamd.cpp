// modslamd: the modslam SLAM daemon. Subscribes to the camera topics over Fast DDS, runs the composition of
// --config on them and publishes poses, keyframes, map points, status and stage timings (docs/topics.md)
// until SIGINT or SIGTERM; then it stops cleanly (reception first, every accepted frame tracked and
// published, threads joined, participant deleted) and exits 0. A bad config or DDS profile exits 1 with a
// message saying what is wrong.
#include <csignal>
#include <iostream>
#include <pthread.h>

#include <CLI/CLI.hpp>

#include "components/component_catalogue.hpp"
#include "core/logging/log.hpp"
#include "services/daemon/slam_daemon.hpp"

using namespace modslam;

int main(int argc, char** argv) {
  CLI::App app{"modslam SLAM daemon: camera topics in, poses, map, status and timings out over Fast DDS"};
  std::string config, dds_profile, participant_profile = "modslam_shm", log_level = "info";
  int domain = 0;
  app.add_option("--config", config, "camera/composition config (bringup/config/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  auto* profile_option =
      app.add_option("--dds-profile", dds_profile, "Fast DDS XML profiles file (bringup/dds/profiles.xml)")
          ->check(CLI::ExistingFile);
  app.add_option("--dds-participant-profile", participant_profile, "participant profile in --dds-profile")
      ->capture_default_str()
      ->needs(profile_option);
  app.add_option("--domain", domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  // Blocked before any thread exists, so every thread (DDS, logging, pipeline) inherits the mask and the
  // signals wait for sigwait below: the stop runs on this thread, not in an asynchronous handler.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  try {
    log::configure(log_level);
    DaemonOptions options;
    options.config = config;
    options.participant.domain = domain;
    options.participant.name = "modslamd";
    if (!dds_profile.empty()) {
      options.participant.profile_file = dds_profile;
      options.participant.profile = participant_profile;
    }
    SlamDaemon daemon(options, builtinComponents());
    daemon.start();
    int received = 0;
    sigwait(&stop_signals, &received);
    log::get("daemon")->info("{}: stopping", received == SIGINT ? "SIGINT" : "SIGTERM");
    daemon.stop();
  } catch (const std::exception& e) {
    std::cerr << "modslamd: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
