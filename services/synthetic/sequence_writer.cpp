#include "services/synthetic/sequence_writer.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <fstream>
#include <functional>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/seed.hpp"
#include "services/synthetic/synthetic_sensor.hpp"

namespace modslam::synthetic {

namespace fs = std::filesystem;

namespace {

// Fast PNG encoding: at the default level encoding takes longer than rendering. Huffman-only coding is both
// the fastest and, for these noisy images, smaller than full deflate at level 1.
const std::vector<int> kPngParameters = {cv::IMWRITE_PNG_COMPRESSION, 1, cv::IMWRITE_PNG_STRATEGY,
                                         cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY};

// Independent noise streams per frame, so output does not depend on which thread renders which frame.
enum NoiseStream : std::uint64_t { kColourNoise = 0, kDepthNoise = 1, kLeftNoise = 2, kRightNoise = 3 };

cv::RNG noiseRng(const SequenceOptions& options, std::size_t frame, NoiseStream stream) {
  return cv::RNG(mixSeed(options.seed, 4 * static_cast<std::uint64_t>(frame) + stream));
}

// Encoding is serialised: ThreadSanitizer reports a race inside libopencv_imgcodecs 4.6 between two
// concurrent imwrite calls (a string both touch), and ray casting, not PNG encoding, is what the render
// threads are for.
void writeImage(const fs::path& path, const cv::Mat& image) {
  static std::mutex encoder_mutex;
  std::vector<std::uint8_t> png;
  {
    const std::lock_guard lock(encoder_mutex);
    if (!cv::imencode(".png", image, png, kPngParameters))
      throw std::runtime_error(path.string() + ": cannot encode image");
  }
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  if (!out) throw std::runtime_error(path.string() + ": cannot write image");
}

// Writes a text file in one go so that a failure anywhere (disk full, bad path) is reported with its name.
void writeText(const fs::path& path, const std::string& text) {
  std::ofstream file(path);
  file << text;
  file.close();
  if (!file) throw std::runtime_error(path.string() + ": cannot write file");
}

// Runs work(i) for every frame on `threads` workers. The first exception stops the remaining frames and is
// rethrown here once every worker has finished.
void forEachFrame(std::size_t frames, unsigned threads, const std::function<void(std::size_t)>& work) {
  const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(threads == 0 ? hardware : threads, frames);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto worker = [&] {
    for (std::size_t i = next++; i < frames && !failed; i = next++) {
      try {
        work(i);
      } catch (...) {
        const std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t w = 0; w < workers; ++w)
    pool.emplace_back(worker);
  for (auto& thread : pool)
    thread.join();
  if (error) std::rethrow_exception(error);
}

void checkOptions(const Trajectory& trajectory, const SequenceOptions& options) {
  if (trajectory.empty()) throw std::invalid_argument("cannot write a synthetic sequence without poses");
  if (!(options.noise_level >= 0) || !std::isfinite(options.noise_level))
    throw std::invalid_argument("noise level must be zero or positive");
}

// Numbers in sensor.yaml always carry a decimal point so that YAML and OpenCV readers see floats.
std::string yamlNumber(double value) {
  std::ostringstream text;
  text << std::setprecision(15) << value;
  std::string result = text.str();
  if (result.find_first_of(".en") == std::string::npos) result += ".0";
  return result;
}

std::string euRoCSensorYaml(const std::string& name, const SE3& T_body_sensor, const PinholeCamera& camera,
                            double rate_hz) {
  const Eigen::Matrix4d m = T_body_sensor.matrix();
  std::ostringstream yaml;
  yaml << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: modslam synthetic " << name
       << "\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    if (r > 0) yaml << ",\n         ";
    for (int c = 0; c < 4; ++c)
      yaml << (c > 0 ? ", " : "") << yamlNumber(m(r, c));
  }
  yaml << "]\n\n# Camera specific definitions.\nrate_hz: " << yamlNumber(rate_hz) << "\nresolution: ["
       << camera.width() << ", " << camera.height() << "]\ncamera_model: pinhole\nintrinsics: ["
       << yamlNumber(camera.fx()) << ", " << yamlNumber(camera.fy()) << ", " << yamlNumber(camera.cx())
       << ", " << yamlNumber(camera.cy()) << "] #fu, fv, cu, cv\ndistortion_model: radial-tangential\n"
       << "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n";
  return yaml.str();
}

std::string euRoCGroundTruth(const Trajectory& trajectory) {
  std::ostringstream csv;
  csv << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
         "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
         "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
         "b_a_RS_S_z [m s^-2]\n"
      << std::fixed << std::setprecision(9);
  for (const StampedPose& pose : trajectory) {
    const Eigen::Vector3d& p = pose.T_world_camera.translation();
    const Eigen::Quaterniond& q = pose.T_world_camera.rotation();
    csv << euRoCStampNanoseconds(pose.stamp) << ',' << p.x() << ',' << p.y() << ',' << p.z() << ',' << q.w()
        << ',' << q.x() << ',' << q.y() << ',' << q.z();
    // Velocities and IMU biases are unknown to a camera-only simulation.
    for (int i = 0; i < 9; ++i)
      csv << ",0";
    csv << '\n';
  }
  return csv.str();
}

double moverCoverage(const cv::Mat& mover_mask) {
  return static_cast<double>(cv::countNonZero(mover_mask)) / static_cast<double>(mover_mask.total());
}

// movers.txt: the movers' ground truth, in the units and quaternion order of groundtruth.txt.
std::string moverTrajectories(const Trajectory& trajectory, const WalkingMovers& movers) {
  std::ostringstream text;
  text << "# walking movers: pose of each mover's box centre (x along its walking direction, z up) and the\n"
          "# box's full size along those axes, per frame\n"
          "# timestamp id tx ty tz qx qy qz qw length width height\n"
       << std::fixed;
  for (const StampedPose& pose : trajectory) {
    for (int k = 0; k < movers.count(); ++k) {
      const SE3 T_world_mover = movers.pose(k, pose.stamp);
      const Eigen::Vector3d size = 2.0 * movers.box(k, pose.stamp).half_size;
      text << std::setprecision(6) << pose.stamp << ' ' << k << std::setprecision(9);
      for (const double x : T_world_mover.toTum())
        text << ' ' << x;
      text << std::setprecision(6) << ' ' << size.x() << ' ' << size.y() << ' ' << size.z() << '\n';
    }
  }
  return text.str();
}

// mover_coverage.txt: how much of each (left) image the movers hide.
std::string coverageText(const Trajectory& trajectory, const std::vector<double>& coverage) {
  std::ostringstream text;
  text << "# fraction of the image's pixels that show a walking mover (the left image for stereo)\n"
          "# timestamp fraction\n"
       << std::fixed;
  for (std::size_t i = 0; i < trajectory.size(); ++i)
    text << std::setprecision(6) << trajectory[i].stamp << ' ' << coverage[i] << '\n';
  return text.str();
}

void writeMoverFiles(const fs::path& directory, const Trajectory& trajectory, const WalkingMovers& movers,
                     const std::vector<double>& coverage) {
  writeText(directory / "movers.txt", moverTrajectories(trajectory, movers));
  writeText(directory / "mover_coverage.txt", coverageText(trajectory, coverage));
}

}  // namespace

std::string tumStampName(double stamp) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6f", stamp);
  return text;
}

std::int64_t euRoCStampNanoseconds(double stamp) {
  return std::llround(stamp * 1e9);
}

std::vector<double> writeRgbdSequence(const fs::path& directory, const TexturedRoomScene& scene,
                                      const Trajectory& trajectory, const RgbdCamera& camera,
                                      const SequenceOptions& options, const WalkingMovers& movers) {
  checkOptions(trajectory, options);
  const bool with_movers = movers.count() > 0;
  fs::create_directories(directory / "rgb");
  fs::create_directories(directory / "depth");
  if (with_movers) fs::create_directories(directory / "mask");
  std::vector<double> coverage(trajectory.size(), 0.0);
  forEachFrame(trajectory.size(), options.threads, [&](std::size_t i) {
    RenderedRgbd view =
        renderRgbd(scene, camera.camera, trajectory[i].T_world_camera, movers.at(trajectory[i].stamp));
    cv::RNG colour_rng = noiseRng(options, i, kColourNoise);
    cv::RNG depth_rng = noiseRng(options, i, kDepthNoise);
    addPixelNoise(view.colour, options.noise_level, colour_rng);
    const cv::Mat depth =
        recordDepth(view.depth, view.incidence_cosine, camera.depth_scale, options.noise_level, depth_rng);
    const std::string name = tumStampName(trajectory[i].stamp) + ".png";
    writeImage(directory / "rgb" / name, view.colour);
    writeImage(directory / "depth" / name, depth);
    if (with_movers) {
      writeImage(directory / "mask" / name, view.mover);
      coverage[i] = moverCoverage(view.mover);
    }
  });

  std::string rgb = "# color images\n# file: 'modslam_synth'\n# timestamp filename\n";
  std::string depth = "# depth maps\n# file: 'modslam_synth'\n# timestamp filename\n";
  std::string associations;
  for (const StampedPose& pose : trajectory) {
    const std::string stamp = tumStampName(pose.stamp);
    rgb += stamp + " rgb/" + stamp + ".png\n";
    depth += stamp + " depth/" + stamp + ".png\n";
    associations += stamp + " rgb/" + stamp + ".png " + stamp + " depth/" + stamp + ".png\n";
  }
  writeText(directory / "rgb.txt", rgb);
  writeText(directory / "depth.txt", depth);
  writeText(directory / "associations.txt", associations);
  writeTumTrajectory(trajectory, directory / "groundtruth.txt");
  saveCalibration(camera, directory / "calibration.yaml");
  if (with_movers) writeMoverFiles(directory, trajectory, movers, coverage);
  return coverage;
}

std::vector<double> writeStereoSequence(const fs::path& directory, const TexturedRoomScene& scene,
                                        const Trajectory& trajectory, const StereoCalibration& calibration,
                                        const SequenceOptions& options, const WalkingMovers& movers) {
  checkOptions(trajectory, options);
  if (trajectory.size() < 2)
    throw std::invalid_argument("a stereo sequence needs at least two frames (its rate)");
  const SE3& T_left_right = calibration.rig.T_left_right;
  const Eigen::Vector3d& t = T_left_right.translation();
  if (!calibration.rectified || T_left_right.rotationAngle() > 1e-9 || !(t.x() > 0) ||
      std::abs(t.y()) > 1e-9 || std::abs(t.z()) > 1e-9)
    throw std::invalid_argument(
        "synthetic stereo is rendered rectified: the rig must be rectified, right camera on +x");
  const StereoCamera camera = rectifiedStereoCamera(calibration);

  const fs::path mav0 = directory / "mav0";
  fs::create_directories(mav0 / "cam0" / "data");
  fs::create_directories(mav0 / "cam1" / "data");
  fs::create_directories(mav0 / "state_groundtruth_estimate0");
  const bool with_movers = movers.count() > 0;
  if (with_movers) {
    fs::create_directories(mav0 / "cam0" / "mask");
    fs::create_directories(mav0 / "cam1" / "mask");
  }
  std::vector<double> coverage(trajectory.size(), 0.0);
  forEachFrame(trajectory.size(), options.threads, [&](std::size_t i) {
    RenderedStereo pair =
        renderStereo(scene, camera, trajectory[i].T_world_camera, movers.at(trajectory[i].stamp));
    cv::RNG left_rng = noiseRng(options, i, kLeftNoise);
    cv::RNG right_rng = noiseRng(options, i, kRightNoise);
    addPixelNoise(pair.left, options.noise_level, left_rng);
    addPixelNoise(pair.right, options.noise_level, right_rng);
    const std::string name = std::to_string(euRoCStampNanoseconds(trajectory[i].stamp)) + ".png";
    writeImage(mav0 / "cam0" / "data" / name, pair.left);
    writeImage(mav0 / "cam1" / "data" / name, pair.right);
    if (with_movers) {
      writeImage(mav0 / "cam0" / "mask" / name, pair.left_mover);
      writeImage(mav0 / "cam1" / "mask" / name, pair.right_mover);
      coverage[i] = moverCoverage(pair.left_mover);
    }
  });

  std::string index = "#timestamp [ns],filename\n";
  for (const StampedPose& pose : trajectory) {
    const std::string ns = std::to_string(euRoCStampNanoseconds(pose.stamp));
    index += ns + "," + ns + ".png\n";
  }
  const double duration = trajectory.back().stamp - trajectory.front().stamp;
  if (!(duration > 0)) throw std::invalid_argument("stereo sequence stamps must increase");
  const double rate_hz = (trajectory.size() - 1) / duration;
  writeText(mav0 / "cam0" / "data.csv", index);
  writeText(mav0 / "cam1" / "data.csv", index);
  writeText(mav0 / "cam0" / "sensor.yaml", euRoCSensorYaml("cam0", SE3(), calibration.rig.left, rate_hz));
  writeText(mav0 / "cam1" / "sensor.yaml",
            euRoCSensorYaml("cam1", T_left_right, calibration.rig.right, rate_hz));
  writeText(mav0 / "state_groundtruth_estimate0" / "data.csv", euRoCGroundTruth(trajectory));
  writeTumTrajectory(trajectory, directory / "groundtruth.txt");
  saveCalibration(calibration, directory / "calibration.yaml");
  if (with_movers) writeMoverFiles(directory, trajectory, movers, coverage);
  return coverage;
}

}  // namespace modslam::synthetic
