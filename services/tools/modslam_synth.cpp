// modslam_synth: renders a synthetic RGB-D (TUM layout) or rectified stereo (EuRoC layout) sequence of the
// textured room, with exact ground truth, for testing and benchmarking without real recordings. --movers N
// adds people walking through the room in front of the camera (dynamic scenes), with their ground truth.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <numeric>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/datasets/odometry_file.hpp"
#include "services/synthetic/drifting_odometry.hpp"
#include "services/synthetic/sequence_writer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/textured_room_scene.hpp"
#include "services/synthetic/walking_movers.hpp"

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
  int movers = 0, laps = 1;
  double dwell = 0;
  std::uint64_t mover_seed = 1;
  OdometryDrift drift;
  app.add_option("--out", out, "Output directory (created if missing)")->required();
  app.add_option("--frames", frames, "Number of frames")->check(CLI::Range(2, 1000000));
  app.add_option("--trajectory", trajectory_name, "Camera path")
      ->check(CLI::IsMember({"loop", "line", "figure8", "shake"}));
  app.add_option("--laps", laps, "Fly the (closed) path this many times over the frames")
      ->check(CLI::Range(1, 10000));
  app.add_option("--dwell", dwell,
                 "Seconds the camera holds still at the (closed) path's start at the start of every lap")
      ->check(CLI::Range(0.0, 1e6));
  app.add_flag("--stereo", stereo, "Rectified stereo pair (EuRoC layout) instead of RGB-D (TUM layout)");
  app.add_option("--noise", noise, "Noise level scaling pixel and depth noise; 0 = exact")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--seed", seed, "Seed of the textures and the noise");
  app.add_option("--fps", fps, "Frame rate in Hz")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--movers", movers, "People-sized textured boxes walking in front of the camera; 0 = static")
      ->check(CLI::Range(0, 255));
  app.add_option("--mover-seed", mover_seed, "Seed of the movers' shapes, textures and paths");
  app.add_option("--odometry-scale-error", drift.scale_error,
                 "odometry.txt, the simulated external odometry: distance over-reported by this fraction")
      ->check(CLI::Range(-0.5, 0.5));
  app.add_option("--odometry-turn", drift.turn_deg_per_metre,
                 "odometry.txt: its drift in heading, degrees per metre travelled")
      ->check(CLI::Range(-90.0, 90.0));
  CLI11_PARSE(app, argc, argv);
  drift.seed = seed;

  try {
    const auto start = std::chrono::steady_clock::now();
    const modslam::Trajectory trajectory =
        makeSyntheticTrajectory(parseTrajectoryKind(trajectory_name), frames, fps, laps, dwell);
    const TexturedRoomScene scene(seed);
    SequenceOptions options;
    options.noise_level = noise;
    options.seed = seed;
    MoverOptions mover_options;
    mover_options.count = movers;
    mover_options.seed = mover_seed;
    const WalkingMovers walking(scene, trajectory,
                                stereo ? syntheticStereoCalibration().rig.left : syntheticRgbdCamera().camera,
                                mover_options);
    const std::vector<double> coverage =
        stereo ? writeStereoSequence(out, scene, trajectory, syntheticStereoCalibration(), options, walking)
               : writeRgbdSequence(out, scene, trajectory, syntheticRgbdCamera(), options, walking);
    modslam::writeOdometryFile(simulateDriftingOdometry(trajectory, drift),
                               std::filesystem::path(out) / "odometry.txt");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("modslam_synth: %d %s frames, trajectory %s, path length %.2f m, %.1f s -> %s\n", frames,
                stereo ? "stereo" : "RGB-D", trajectory_name.c_str(), pathLength(trajectory), seconds,
                out.c_str());
    if (movers > 0) {
      const auto peak = std::max_element(coverage.begin(), coverage.end());
      const double mean = std::accumulate(coverage.begin(), coverage.end(), 0.0) / coverage.size();
      std::printf("modslam_synth: %d movers (seed %llu), coverage peak %.1f%% at %.3f s, mean %.1f%%\n",
                  movers, static_cast<unsigned long long>(mover_seed), 100.0 * *peak,
                  trajectory[peak - coverage.begin()].stamp, 100.0 * mean);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "modslam_synth: %s\n", e.what());
    return 1;
  }
  return 0;
}
