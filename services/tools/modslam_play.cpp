// modslam_play: publishes a recorded dataset (TUM, EuRoC, KITTI, synthetic) over DDS as a live camera
// stream for modslamd: the calibration first, then the frames at their recorded pace times --rate.
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include <CLI/CLI.hpp>

#include "core/logging/log.hpp"
#include "services/dds/dataset_player.hpp"
#include "services/dds/termination_signals.hpp"
#include "services/tools/participant_options.hpp"

// Inside namespace modslam: Fast DDS declares a global namespace `dds` too, which would make `dds::`
// ambiguous under a using-directive.
namespace modslam {

int playMain(int argc, char** argv) {
  CLI::App app{"Publish a recorded dataset over DDS as a live camera stream"};
  std::string dataset_dir, calibration, log_level = "info";
  dds::ParticipantOptions participant;
  participant.name = "modslam_play";
  dds::PlaybackOptions playback;
  double wait_subscribers_s = 5.0;
  app.add_option("--dataset", dataset_dir, "dataset folder (TUM, EuRoC, KITTI, synthetic)")->required();
  app.add_option("--calibration", calibration, "calibration YAML (needed for TUM downloads)");
  app.add_option("--rate", playback.rate, "speed over the recorded pace (2 = twice as fast, 0 = unpaced)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--loop", playback.loop, "replay until stopped; stamps keep increasing across passes");
  dds::addParticipantOptions(app, participant);
  app.add_option("--camera-id", playback.camera_id, "camera id in the calibration and frames");
  app.add_option("--wait-subscribers", wait_subscribers_s, "seconds to wait for a frame reader")
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--first-frame", playback.first_frame, "skip frames before this index");
  app.add_option("--max-frames", playback.max_frames, "publish at most this many frames per pass (0 = all)");
  app.add_option("--prefetch", playback.prefetch_frames,
                 "frames decoded ahead; playback starts once they are")
      ->check(CLI::Range(1, 100000));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  // Before any thread exists, so the signals reach only the wait below.
  dds::blockTerminationSignals();
  try {
    log::configure(log_level);
    playback.wait_for_subscriber = std::chrono::milliseconds(std::llround(wait_subscribers_s * 1000));
    const auto dataset = openDataset(dataset_dir, calibration);
    dds::DatasetPlayer player(*dataset, participant, playback);
    log::get("play")->info("{} frames of {} ({}) on domain {}", dataset->size(), dataset_dir, dataset->kind(),
                           participant.domain);

    dds::PlaybackSummary summary;
    std::exception_ptr failure;
    std::atomic<bool> finished{false};
    std::thread playing([&] {
      try {
        summary = player.run();
      } catch (...) {
        failure = std::current_exception();
      }
      finished = true;
    });
    while (!finished)
      if (dds::waitForTerminationSignal(std::chrono::milliseconds(50))) player.stop();
    playing.join();
    if (failure) std::rethrow_exception(failure);

    std::printf(
        "modslam_play: %zu frames published in %zu pass(es) over %.2f s, achieved %.2f Hz (asked %.2f Hz)\n",
        summary.frames_published, summary.passes, summary.publish_seconds, summary.achieved_rate_hz,
        summary.nominal_rate_hz);
    if (summary.lateness_ms.count > 0) {
      std::printf("schedule error (ms): p50 %.3f  p90 %.3f  p99 %.3f  max %.3f; late (> %lld ms): %zu",
                  summary.lateness_ms.p50, summary.lateness_ms.p90, summary.lateness_ms.p99,
                  summary.lateness_ms.max, static_cast<long long>(dds::kLateFrameThreshold.count()),
                  summary.late_frames);
      if (summary.late_from_decoding > 0)
        std::printf(", %zu of them not decoded in time (raise --prefetch)", summary.late_from_decoding);
      std::printf("\n");
    }
    if (summary.frames_refused > 0)
      std::printf("warning: the writer refused %zu frames\n", summary.frames_refused);
    if (!summary.subscriber_matched) std::printf("warning: no frame reader matched\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "modslam_play: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace modslam

int main(int argc, char** argv) {
  return modslam::playMain(argc, argv);
}
