// A composition is data: a YAML file naming the component that fills each slot of the pipeline, with its
// parameters, e.g.
//
//   composition: orbslam2_rgbd
//   tracking:
//     extractor: {component: orb_extractor, params: {features: 1000}}
//
// Sections (tracking, mapping, ...) hold slots; a slot is a map with `component` and optional `params`.
// Pipelines ask for the slots they have; `finish()` then rejects any section or slot nobody asked for.
// `extends: other.yaml` (relative to the file) starts from another composition and overrides it key by key;
// changing a slot's component replaces that slot whole.
#pragma once

#include <filesystem>
#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

#include "core/composition/parameters.hpp"

namespace modslam {

struct SlotConfig {
  std::string path;       // e.g. "tracking.extractor"
  std::string component;  // registered name
  Parameters parameters;
};

class Composition {
 public:
  // Throws ConfigError naming the file for unreadable or non-map YAML; resolves `extends`.
  static Composition load(const std::filesystem::path& file);
  static Composition parse(const std::string& yaml_text, const std::string& origin = "<string>");

  const std::string& name() const { return name_; }
  const std::string& origin() const { return origin_; }

  // The slot `section.slot`; throws ConfigError if missing or without `component`.
  SlotConfig slot(const std::string& section, const std::string& slot);
  bool hasSlot(const std::string& section, const std::string& slot) const;
  // Free-form settings of a section that are not slots (e.g. queue capacities), checked like parameters.
  Parameters settings(const std::string& section);
  // The raw node of a top-level key not interpreted by the composition itself (e.g. "camera").
  YAML::Node raw(const std::string& key);

  // Throws ConfigError for any top-level key or slot that was never asked for.
  void finish() const;

 private:
  Composition(YAML::Node root, std::string origin);

  YAML::Node root_;
  std::string origin_;
  std::string name_;
  std::set<std::string> used_;  // "section" and "section.slot" entries that were asked for
};

}  // namespace modslam
