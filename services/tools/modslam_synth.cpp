// modslam_synth: renders a synthetic RGB-D (TUM layout) or rectified stereo (EuRoC layout) sequence of the
// textured room, with exact ground truth, for testing and benchmarking without real recordings.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "services/synthetic/sequence_writer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/textured_room_scene.hpp"

int main(int argc, char** argv) {
  using namespace modslam::synthetic;
  CLI::App app{"Render a synthetic RGB-D or stereo sequence of a textured room with exact ground truth"};
  std::string out;
  int frames = 600;
  std::string trajectory_name = "loop";
  bool stereo = false;
  double noise = 1.0;
  std::uint64_t seed = 1;
  double fps = 30.0;
  app.add_option("--out", out, "Output directory (created if missing)")->required();
  app.add_option("--frames", frames, "Number of frames")->check(CLI::Range(2, 1000000));
  app.add_option("--trajectory", trajectory_name, "Camera path")
      ->check(CLI::IsMember({"loop", "line", "figure8", "shake"}));
  app.add_flag("--stereo", stereo, "Rectified stereo pair (EuRoC layout) instead of RGB-D (TUM layout)");
  app.add_option("--noise", noise, "Noise level scaling pixel and depth noise; 0 = exact")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--seed", seed, "Seed of the textures and the noise");
  app.add_option("--fps", fps, "Frame rate in Hz")->check(CLI::Range(1.0, 1000.0));
  CLI11_PARSE(app, argc, argv);

  try {
    const auto start = std::chrono::steady_clock::now();
    const modslam::Trajectory trajectory =
        makeSyntheticTrajectory(parseTrajectoryKind(trajectory_name), frames, fps);
    const TexturedRoomScene scene(seed);
    SequenceOptions options;
    options.noise_level = noise;
    options.seed = seed;
    if (stereo) {
      writeStereoSequence(out, scene, trajectory, syntheticStereoCalibration(), options);
    } else {
      writeRgbdSequence(out, scene, trajectory, syntheticRgbdCamera(), options);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("modslam_synth: %d %s frames, trajectory %s, path length %.2f m, %.1f s -> %s\n", frames,
                stereo ? "stereo" : "RGB-D", trajectory_name.c_str(), pathLength(trajectory), seconds,
                out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "modslam_synth: %s\n", e.what());
    return 1;
  }
  return 0;
}
