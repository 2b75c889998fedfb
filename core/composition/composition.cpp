#include "core/composition/composition.hpp"

namespace modslam {

Composition::Composition(YAML::Node root, std::string origin)
    : root_(std::move(root)), origin_(std::move(origin)) {
  if (!root_.IsMap()) throw ConfigError(origin_ + ": a composition must be a YAML map");
  if (root_["composition"]) name_ = root_["composition"].as<std::string>();
  used_.insert("composition");
}

namespace {

// Child values override base values key by key; a slot whose component changes is replaced whole, since the
// base's parameters belong to the other component.
YAML::Node merge(const YAML::Node& base, const YAML::Node& child) {
  if (!base.IsMap() || !child.IsMap()) return YAML::Clone(child);
  if (base["component"] && child["component"] &&
      base["component"].as<std::string>() != child["component"].as<std::string>())
    return YAML::Clone(child);
  YAML::Node merged = YAML::Clone(base);
  for (const auto& entry : child) {
    const auto key = entry.first.as<std::string>();
    merged[key] = merged[key] ? merge(merged[key], entry.second) : YAML::Clone(entry.second);
  }
  return merged;
}

YAML::Node loadWithExtends(const std::filesystem::path& file, int depth) {
  if (depth > 8) throw ConfigError(file.string() + ": 'extends' chain is too deep (a cycle?)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot open composition file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap() || !root["extends"]) return root;
  const auto base_path = file.parent_path() / root["extends"].as<std::string>();
  YAML::Node base = loadWithExtends(base_path, depth + 1);
  root.remove("extends");
  return merge(base, root);
}

}  // namespace

Composition Composition::load(const std::filesystem::path& file) {
  return Composition(loadWithExtends(file, 0), file.string());
}

Composition Composition::parse(const std::string& yaml_text, const std::string& origin) {
  try {
    return Composition(YAML::Load(yaml_text), origin);
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin + ": not valid YAML: " + e.what());
  }
}

bool Composition::hasSlot(const std::string& section, const std::string& slot) const {
  return root_[section] && root_[section].IsMap() && root_[section][slot];
}

SlotConfig Composition::slot(const std::string& section, const std::string& slot) {
  const std::string path = section + "." + slot;
  used_.insert(section);
  used_.insert(path);
  if (!hasSlot(section, slot)) throw ConfigError(origin_ + ": " + path + ": slot is missing");
  const YAML::Node node = root_[section][slot];
  if (!node.IsMap() || !node["component"])
    throw ConfigError(origin_ + ": " + path + ": a slot needs 'component: <name>'");
  for (const auto& entry : node) {
    const auto key = entry.first.as<std::string>();
    if (key != "component" && key != "params")
      throw ConfigError(origin_ + ": " + path + "." + key +
                        ": unknown key (a slot has 'component' and 'params')");
  }
  return SlotConfig{path, node["component"].as<std::string>(), Parameters(node["params"], path + ".params")};
}

Parameters Composition::settings(const std::string& section) {
  used_.insert(section);
  used_.insert(section + ".settings");
  return Parameters(root_[section] ? root_[section]["settings"] : YAML::Node(), section + ".settings");
}

YAML::Node Composition::raw(const std::string& key) {
  used_.insert(key);
  used_.insert(key + ".*");  // its inner keys belong to whoever interprets it
  return root_[key];
}

void Composition::finish() const {
  std::string unknown;
  for (const auto& top : root_) {
    const auto section = top.first.as<std::string>();
    if (!used_.count(section)) {
      unknown += (unknown.empty() ? "" : ", ") + section;
      continue;
    }
    if (!top.second.IsMap() || section == "composition") continue;
    for (const auto& entry : top.second) {
      const auto path = section + "." + entry.first.as<std::string>();
      if (!used_.count(path) && used_.count(section) && !used_.count(section + ".*"))
        unknown += (unknown.empty() ? "" : ", ") + path;
    }
  }
  if (!unknown.empty())
    throw ConfigError(origin_ + ": unknown section(s) or slot(s) nobody uses: " + unknown);
}

}  // namespace modslam
