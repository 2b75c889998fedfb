#include "core/camera/calibration.hpp"

#include <fstream>

#include <yaml-cpp/yaml.h>

namespace modslam {

namespace {

template <class T>
T required(const YAML::Node& node, const std::string& key, const std::filesystem::path& path,
           const std::string& prefix = "") {
  const YAML::Node value = node[key];
  if (!value) throw CalibrationError(path.string() + ": missing key '" + prefix + key + "'");
  try {
    return value.as<T>();
  } catch (const YAML::Exception& e) {
    throw CalibrationError(path.string() + ": key '" + prefix + key + "' has the wrong type (line " +
                           std::to_string(value.Mark().line + 1) + ")");
  }
}

RadTanDistortion readDistortion(const YAML::Node& node, const std::filesystem::path& path,
                                const std::string& prefix) {
  const YAML::Node d = node["distortion"];
  if (!d) return {};
  if (!d.IsSequence() || (d.size() != 4 && d.size() != 5))
    throw CalibrationError(path.string() + ": key '" + prefix +
                           "distortion' must list 4 or 5 radtan coefficients (k1 k2 p1 p2 [k3])");
  RadTanDistortion r;
  r.k1 = d[0].as<double>();
  r.k2 = d[1].as<double>();
  r.p1 = d[2].as<double>();
  r.p2 = d[3].as<double>();
  if (d.size() == 5) r.k3 = d[4].as<double>();
  return r;
}

PinholeCamera readPinhole(const YAML::Node& node, int width, int height, const std::filesystem::path& path,
                          const std::string& prefix) {
  try {
    return PinholeCamera(width, height, required<double>(node, "fx", path, prefix),
                         required<double>(node, "fy", path, prefix),
                         required<double>(node, "cx", path, prefix),
                         required<double>(node, "cy", path, prefix), readDistortion(node, path, prefix));
  } catch (const std::invalid_argument& e) {
    throw CalibrationError(path.string() + ": " + prefix + e.what());
  }
}

SE3 readTransform(const YAML::Node& node, const std::filesystem::path& path, const std::string& key) {
  std::vector<double> values;
  try {
    values = node.as<std::vector<double>>();
  } catch (const YAML::Exception&) {
  }
  if (values.size() != 16 && values.size() != 12)
    throw CalibrationError(path.string() + ": '" + key + "' must have 12 or 16 row-major values");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (std::size_t i = 0; i < values.size(); ++i)
    m(i / 4, i % 4) = values[i];
  return SE3::fromMatrix(m);
}

void writeTransform(YAML::Emitter& out, const char* key, const SE3& transform) {
  const Eigen::Matrix4d m = transform.matrix();
  std::vector<double> values;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      values.push_back(m(i, j));
  out << YAML::Key << key << YAML::Value << YAML::Flow << values;
}

void writePinhole(YAML::Emitter& out, const PinholeCamera& c) {
  out << YAML::Key << "fx" << YAML::Value << c.fx() << YAML::Key << "fy" << YAML::Value << c.fy();
  out << YAML::Key << "cx" << YAML::Value << c.cx() << YAML::Key << "cy" << YAML::Value << c.cy();
  const auto d = c.distortion().asOpenCv();
  out << YAML::Key << "distortion" << YAML::Value << YAML::Flow << std::vector<double>(d.begin(), d.end());
}

}  // namespace

CameraCalibration loadCalibration(const std::filesystem::path& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::BadFile&) {
    throw CalibrationError(path.string() + ": cannot open calibration file");
  } catch (const YAML::Exception& e) {
    throw CalibrationError(path.string() + ": not valid YAML: " + e.what());
  }
  return parseCalibration(root, path.string());
}

CameraCalibration parseCalibration(const YAML::Node& root, const std::string& origin) {
  const std::filesystem::path path(origin);
  if (!root.IsMap()) throw CalibrationError(origin + ": calibration must be a YAML map");
  const auto type = required<std::string>(root, "type", path);
  const int width = required<int>(root, "width", path);
  const int height = required<int>(root, "height", path);
  const PinholeCamera left = readPinhole(root, width, height, path, "");
  if (type == "rgbd") {
    RgbdCamera rgbd{left, required<double>(root, "depth_scale", path),
                    root["baseline"] ? root["baseline"].as<double>() : 0.08};
    if (!(rgbd.depth_scale > 0)) throw CalibrationError(path.string() + ": 'depth_scale' must be positive");
    if (const YAML::Node depth = root["depth_camera"]) {
      const int depth_width = depth["width"] ? depth["width"].as<int>() : width;
      const int depth_height = depth["height"] ? depth["height"].as<int>() : height;
      DepthSensor sensor{readPinhole(depth, depth_width, depth_height, path, "depth_camera."), SE3()};
      if (depth["T_color_depth"])
        sensor.T_color_depth = readTransform(depth["T_color_depth"], path, "depth_camera.T_color_depth");
      rgbd.unregistered_depth = sensor;
    }
    return rgbd;
  }
  if (type == "stereo") {
    StereoCalibration stereo;
    stereo.rectified = root["rectified"] ? root["rectified"].as<bool>() : false;
    stereo.rig.left = left;
    stereo.rig.right = root["right"] ? readPinhole(root["right"], width, height, path, "right.") : left;
    if (root["T_left_right"]) {
      stereo.rig.T_left_right = readTransform(root["T_left_right"], path, "T_left_right");
    } else {
      const double baseline = required<double>(root, "baseline", path);
      stereo.rig.T_left_right = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(baseline, 0, 0));
    }
    if (stereo.rig.T_left_right.translation().norm() < 1e-6)
      throw CalibrationError(path.string() + ": stereo baseline must not be zero");
    return stereo;
  }
  throw CalibrationError(path.string() + ": key 'type' must be 'rgbd' or 'stereo', not '" + type + "'");
}

void saveCalibration(const CameraCalibration& calibration, const std::filesystem::path& path) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::visit(
      [&](const auto& c) {
        using T = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<T, RgbdCamera>) {
          out << YAML::Key << "type" << YAML::Value << "rgbd";
          out << YAML::Key << "width" << YAML::Value << c.camera.width();
          out << YAML::Key << "height" << YAML::Value << c.camera.height();
          writePinhole(out, c.camera);
          out << YAML::Key << "depth_scale" << YAML::Value << c.depth_scale;
          out << YAML::Key << "baseline" << YAML::Value << c.baseline;
          if (c.unregistered_depth) {
            out << YAML::Key << "depth_camera" << YAML::Value << YAML::BeginMap;
            out << YAML::Key << "width" << YAML::Value << c.unregistered_depth->camera.width();
            out << YAML::Key << "height" << YAML::Value << c.unregistered_depth->camera.height();
            writePinhole(out, c.unregistered_depth->camera);
            writeTransform(out, "T_color_depth", c.unregistered_depth->T_color_depth);
            out << YAML::EndMap;
          }
        } else {
          out << YAML::Key << "type" << YAML::Value << "stereo";
          out << YAML::Key << "width" << YAML::Value << c.rig.left.width();
          out << YAML::Key << "height" << YAML::Value << c.rig.left.height();
          writePinhole(out, c.rig.left);
          out << YAML::Key << "rectified" << YAML::Value << c.rectified;
          out << YAML::Key << "right" << YAML::Value << YAML::BeginMap;
          writePinhole(out, c.rig.right);
          out << YAML::EndMap;
          writeTransform(out, "T_left_right", c.rig.T_left_right);
        }
      },
      calibration);
  out << YAML::EndMap;
  std::ofstream file(path);
  if (!file) throw CalibrationError(path.string() + ": cannot write calibration file");
  file << "# modslam camera calibration (see docs/calibration.md)\n" << out.c_str() << "\n";
}

StereoCamera rectifiedStereoCamera(const StereoCalibration& calibration) {
  if (calibration.rectified)
    return StereoCamera{calibration.rig.left, calibration.rig.T_left_right.translation().norm()};
  return StereoRectifier(calibration.rig).rectifiedCamera();
}

}  // namespace modslam
