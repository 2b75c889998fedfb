#include "core/composition/composition.hpp"

#include <algorithm>
#include <iterator>
#include <vector>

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

// A longer `extends` chain is refused: no composition needs so many layers.
constexpr std::size_t kMaxExtendsFiles = 9;

// The files `extends` names: one file or a list of them, each relative to the file that names it.
std::vector<std::filesystem::path> basesOf(const YAML::Node& extends, const std::filesystem::path& file) {
  const ConfigError malformed(file.string() + ": 'extends' must name a file or a list of files");
  std::vector<std::filesystem::path> bases;
  if (extends.IsScalar()) {
    bases.push_back(file.parent_path() / extends.as<std::string>());
  } else if (extends.IsSequence() && extends.size() > 0) {
    for (const auto& name : extends) {
      if (!name.IsScalar()) throw malformed;
      bases.push_back(file.parent_path() / name.as<std::string>());
    }
  } else {
    throw malformed;
  }
  return bases;
}

// `chain` holds the files being loaded, the outermost first: a base already on it is a cycle. A file may
// still be reached twice on different branches (two bases extending the same file), which is no cycle.
YAML::Node loadWithExtends(const std::filesystem::path& file, std::vector<std::filesystem::path>& chain) {
  const auto same_file = [&](const std::filesystem::path& other) {
    return std::filesystem::weakly_canonical(other) == std::filesystem::weakly_canonical(file);
  };
  if (const auto repeat = std::find_if(chain.begin(), chain.end(), same_file); repeat != chain.end()) {
    std::string cycle;
    for (auto it = repeat; it != chain.end(); ++it)
      cycle += it->string() + " -> ";
    throw ConfigError(chain.back().string() + ": 'extends' cycle: " + cycle + file.string());
  }
  if (chain.size() >= kMaxExtendsFiles)
    throw ConfigError(file.string() + ": 'extends' chain is too deep (more than " +
                      std::to_string(kMaxExtendsFiles) + " files)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot open composition file" +
                      (chain.empty() ? "" : " (named by 'extends' in " + chain.back().string() + ")"));
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap() || !root["extends"]) return root;
  // Bases merge in the order listed, each over the ones before; the file's own keys go over them all.
  const std::vector<std::filesystem::path> bases = basesOf(root["extends"], file);
  chain.push_back(file);
  YAML::Node merged = loadWithExtends(bases.front(), chain);
  for (auto base = std::next(bases.begin()); base != bases.end(); ++base)
    merged = merge(merged, loadWithExtends(*base, chain));
  chain.pop_back();
  root.remove("extends");
  return merge(merged, root);
}

}  // namespace

Composition Composition::load(const std::filesystem::path& file) {
  std::vector<std::filesystem::path> chain;
  return Composition(loadWithExtends(file, chain), file.string());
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
